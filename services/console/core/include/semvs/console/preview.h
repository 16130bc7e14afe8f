#pragma once
// Images for viewers: a frame downsampled and compressed (JPEG or PNG) for the
// console and Foxglove's CompressedImage, and the error image |I − I*| between
// the current frame and the servo's desired one. Pure OpenCV, no DDS.
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "semvs/common/status.h"

namespace semvs::console {

struct PreviewOptions {
  int max_width_px = 512;    // wider frames are downsampled (area) to this width
  std::string format = "jpeg";  // "jpeg" | "png"
  int jpeg_quality = 80;     // 1..100

  bool IsValid(std::string* why) const;
};

// Downsamples `image` (CV_8UC1 or CV_16UC1, mono16 scaled to 8 bits) and
// encodes it; InvalidInput for an empty or unsupported image.
Result<std::vector<uint8_t>> EncodePreview(const cv::Mat& image, const PreviewOptions& options);

// |I − I*| as 8 bits (mono16 inputs scaled by 1/256); InvalidInput when the
// sizes or types differ.
Result<cv::Mat> AbsoluteError(const cv::Mat& current, const cv::Mat& desired);

// RFC 4648 base64 (JSON carries bytes this way, as Foxglove expects).
std::string Base64(const uint8_t* data, size_t size);

}  // namespace semvs::console
