#include "semvs/common/image_file.h"

#include <array>
#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace semvs {

std::string_view ImageFormatOf(std::string_view b) {
  const auto starts = [&](std::string_view magic) { return b.substr(0, magic.size()) == magic; };
  if (starts("\x89PNG\r\n\x1a\n")) return "png";
  if (starts(std::string_view("II*\0", 4)) || starts(std::string_view("MM\0*", 4)) ||
      starts(std::string_view("II+\0", 4)) || starts(std::string_view("MM\0+", 4)))
    return "tiff";
  if (b.size() >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6' &&
      (b[2] == ' ' || b[2] == '\t' || b[2] == '\n' || b[2] == '\r' || b[2] == '#'))
    return "pnm";
  if (starts("BM")) return "bmp";
  if (starts("\xff\xd8\xff")) return "jpeg";
  return "";
}

Result<cv::Mat> ReadImageFile(const std::string& path, int flags) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return InvalidInput(path + ": cannot open the file");
  std::array<char, 16> head{};
  in.read(head.data(), head.size());
  if (ImageFormatOf(std::string_view(head.data(), static_cast<size_t>(in.gcount()))).empty())
    return InvalidInput(path + ": not a PNG, TIFF, PNM, BMP or JPEG file (by its first bytes)");
  cv::Mat m;
  try {
    m = cv::imread(path, flags);
  } catch (const cv::Exception& e) {  // a header OpenCV refuses (absurd size...)
    return InvalidInput(path + ": not a readable image (" + e.what() + ")");
  }
  if (m.empty()) return InvalidInput(path + ": not a readable image");
  return m;
}

}  // namespace semvs
