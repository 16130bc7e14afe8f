#include "depth_map_io.h"

#include <algorithm>
#include <filesystem>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace semvs::dfd::tools {

std::string ConfidencePathFor(const std::string& height_path) {
  const std::filesystem::path p(height_path);
  return (p.parent_path() / (p.stem().string() + "_confidence" + p.extension().string())).string();
}

Status SaveDepthMapTiff(const DepthMap& map, const std::string& height_path) {
  const std::string ext = std::filesystem::path(height_path).extension().string();
  if (ext != ".tif" && ext != ".tiff") return InvalidInput("depth map file '" + height_path + "' must end in .tif or .tiff");
  if (map.height_um.type() != CV_32F || map.confidence.type() != CV_32F)
    return InvalidInput("depth map is not 32-bit float");
  try {
    if (!cv::imwrite(height_path, map.height_um)) return Failed("cannot write '" + height_path + "'");
    const std::string conf = ConfidencePathFor(height_path);
    if (!cv::imwrite(conf, map.confidence)) return Failed("cannot write '" + conf + "'");
  } catch (const cv::Exception& e) {
    return Failed("writing '" + height_path + "': " + e.what());
  }
  return Status::Ok();
}

Result<cv::Mat> CameraDepthFilled(const DepthMap& map, double working_distance_um, int* filled) {
  if (!(working_distance_um > 0)) return InvalidInput("working distance must be > 0");
  cv::Mat zc(map.peak_z_um.size(), CV_32F);
  std::vector<float> measured;
  for (int y = 0; y < zc.rows; ++y)
    for (int x = 0; x < zc.cols; ++x) {
      const bool on = map.mask.at<uint8_t>(y, x) != 0;
      zc.at<float>(y, x) = on ? static_cast<float>(working_distance_um + map.peak_z_um.at<float>(y, x)) : 0.f;
      if (on) measured.push_back(zc.at<float>(y, x));
    }
  if (measured.empty()) return InvalidInput("no measured pixel");
  auto mid = measured.begin() + measured.size() / 2;
  std::nth_element(measured.begin(), mid, measured.end());
  zc.setTo(cv::Scalar(*mid), map.mask == 0);
  if (filled) *filled = static_cast<int>(zc.total() - measured.size());
  return zc;
}

}  // namespace semvs::dfd::tools
