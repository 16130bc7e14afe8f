#include "semvs/console/preview.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace semvs::console {

bool PreviewOptions::IsValid(std::string* why) const {
  std::string w;
  if (max_width_px < 16 || max_width_px > 8192) w = "preview max_width_px must lie in [16, 8192]";
  else if (format != "jpeg" && format != "png") w = "preview format must be jpeg or png, not '" + format + "'";
  else if (jpeg_quality < 1 || jpeg_quality > 100) w = "preview jpeg_quality must lie in [1, 100]";
  if (why) *why = w;
  return w.empty();
}

namespace {
cv::Mat To8Bit(const cv::Mat& image) {
  if (image.type() == CV_8UC1) return image;
  cv::Mat out;
  image.convertTo(out, CV_8UC1, 1.0 / 256.0);
  return out;
}
}  // namespace

Result<std::vector<uint8_t>> EncodePreview(const cv::Mat& image, const PreviewOptions& options) {
  if (image.empty()) return InvalidInput("preview of an empty image");
  if (image.type() != CV_8UC1 && image.type() != CV_16UC1) return InvalidInput("preview needs mono8 or mono16");
  cv::Mat small = To8Bit(image);
  if (small.cols > options.max_width_px) {
    const int h = std::max(1, small.rows * options.max_width_px / small.cols);
    cv::resize(small, small, cv::Size(options.max_width_px, h), 0, 0, cv::INTER_AREA);
  }
  std::vector<uint8_t> bytes;
  const bool jpeg = options.format == "jpeg";
  const std::vector<int> params =
      jpeg ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality} : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 1};
  if (!cv::imencode(jpeg ? ".jpg" : ".png", small, bytes, params)) return Status(StatusCode::kFailed, "imencode failed");
  return bytes;
}

Result<cv::Mat> AbsoluteError(const cv::Mat& current, const cv::Mat& desired) {
  if (current.empty() || desired.empty()) return InvalidInput("|I - I*| of an empty image");
  if (current.size() != desired.size() || current.type() != desired.type())
    return InvalidInput("|I - I*|: current " + std::to_string(current.cols) + "x" + std::to_string(current.rows) +
                        " and desired " + std::to_string(desired.cols) + "x" + std::to_string(desired.rows) +
                        " images differ in size or type");
  cv::Mat diff;
  cv::absdiff(current, desired, diff);
  return To8Bit(diff);
}

std::string Base64(const uint8_t* data, size_t size) {
  static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (uint32_t{data[i + 1]} << 8) | data[i + 2];
    for (int s : {18, 12, 6, 0}) out.push_back(kAlphabet[(v >> s) & 63]);
  }
  if (i < size) {
    uint32_t v = uint32_t{data[i]} << 16;
    if (i + 1 < size) v |= uint32_t{data[i + 1]} << 8;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < size ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

}  // namespace semvs::console
