#include "semvs/calibration/image_views.h"

#include <fnmatch.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "semvs/common/image_file.h"

namespace semvs::calibration {

Result<ImageViews> LoadImageViews(const std::string& dir, const std::string& glob,
                                  const std::vector<PatternSpec>& candidates, const DetectOptions& options,
                                  double nominal_px_per_um) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return InvalidInput("images: '" + dir + "' is not a directory");
  ImageViews out;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    std::string lower = name;
    std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
    bool match = false;
    if (!glob.empty()) {
      match = fnmatch(glob.c_str(), name.c_str(), 0) == 0;
    } else {
      for (const char* ext : {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".pgm"})
        match = match || (lower.size() > std::strlen(ext) && lower.rfind(ext) == lower.size() - std::strlen(ext));
    }
    if (match) out.files.push_back(entry.path().string());
  }
  std::sort(out.files.begin(), out.files.end());
  if (out.files.empty())
    return InvalidInput("images: no image in '" + dir + "'" + (glob.empty() ? "" : " matching '" + glob + "'"));
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& f : out.files) {
    const std::string name = fs::path(f).filename().string();
    Result<cv::Mat> read = ReadImageFile(f, cv::IMREAD_GRAYSCALE);
    if (!read.ok()) {
      out.rejected.push_back(name + ": cannot read the image (" + read.status().message() + ")");
      continue;
    }
    const cv::Mat img = std::move(*read);
    auto v = DetectChessboard(img, candidates, options, nominal_px_per_um, name);
    if (v.ok()) {
      out.views.push_back(std::move(v).value());
    } else {
      out.rejected.push_back(v.status().message());
    }
  }
  out.detect_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace semvs::calibration
