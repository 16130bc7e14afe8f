#include "semvs/common/image_file.h"

#include <array>
#include <cstdint>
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

namespace {

constexpr uint64_t kMaxImagePixels = uint64_t(8192) * 8192;

uint32_t Le32(const unsigned char* b) { return b[0] | b[1] << 8 | b[2] << 16 | uint32_t(b[3]) << 24; }
uint32_t Be32(const unsigned char* b) { return uint32_t(b[0]) << 24 | b[1] << 16 | b[2] << 8 | b[3]; }

// Width x height from a PNG (IHDR) or BMP (info header) header, 0 when it
// says nothing; a header's claim is checked before OpenCV allocates for it
// (a 60-byte BMP claimed 27701 x 25860 x 3: 2.1 GB; fuzz target image_readers).
uint64_t ClaimedPixels(std::string_view format, const unsigned char* head, size_t n) {
  if (format == "png" && n >= 24) return uint64_t(Be32(head + 16)) * Be32(head + 20);
  if (format == "bmp" && n >= 26) {
    const int32_t h = static_cast<int32_t>(Le32(head + 22));  // negative: top-down rows
    return uint64_t(static_cast<int32_t>(Le32(head + 18)) < 0 ? 0 : Le32(head + 18)) *
           uint64_t(h < 0 ? -int64_t(h) : int64_t(h));
  }
  return 0;
}

}  // namespace

Result<cv::Mat> ReadImageFile(const std::string& path, int flags) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return InvalidInput(path + ": cannot open the file");
  std::array<char, 32> head{};
  in.read(head.data(), head.size());
  const size_t got = static_cast<size_t>(in.gcount());
  const std::string_view format = ImageFormatOf(std::string_view(head.data(), got));
  if (format.empty()) return InvalidInput(path + ": not a PNG, TIFF, PNM, BMP or JPEG file (by its first bytes)");
  if (const uint64_t px = ClaimedPixels(format, reinterpret_cast<const unsigned char*>(head.data()), got);
      px > kMaxImagePixels)
    return InvalidInput(path + ": its header claims " + std::to_string(px) + " pixels, more than the " +
                        std::to_string(kMaxImagePixels) + " (8192 x 8192) semvs reads");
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
