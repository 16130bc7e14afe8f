#pragma once
// Reading an image file from disk, in the formats semvs reads only.
//
// cv::imread picks a decoder by the file's first bytes, among every codec
// OpenCV was built with. Debian's OpenCV carries GDCM (DICOM) and others that
// abort the whole process on a malformed file (an assert in gdcm::Reader,
// found by the fuzz target image_readers): one corrupt file in a recording
// directory would kill the imaging service. ReadImageFile therefore checks
// the signature first and hands OpenCV only files that begin like PNG, TIFF
// (classic or BigTIFF), PNM (P1–P6), BMP or JPEG; the decoders OpenCV tries
// before those never match such a file, so one of these five decodes it.
#include <string>
#include <string_view>

#include <opencv2/core/mat.hpp>

#include "semvs/common/status.h"

namespace semvs {

// The format a file's first bytes announce ("png", "tiff", "pnm", "bmp",
// "jpeg"), or "" when they announce none of them.
std::string_view ImageFormatOf(std::string_view first_bytes);

// cv::imread(path, flags) for a file in one of the formats above. Refuses,
// with the path and the reason, a missing or unreadable file, any other
// format, a header OpenCV refuses and a file that decodes to nothing.
Result<cv::Mat> ReadImageFile(const std::string& path, int flags);

}  // namespace semvs
