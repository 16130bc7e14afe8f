#pragma once
// Saving a depth map (semvs depth-map, semvs-dfd): the height as a one-page
// 32-bit float TIFF (µm, NaN where masked) and its confidence beside it
// (<stem>_confidence.tiff, 32-bit float, 0 where masked). Tool code: links
// opencv_imgcodecs, which the core does not.
#include <string>

#include "semvs/common/status.h"
#include "semvs/dfd/depth_map.h"

namespace semvs::dfd::tools {

// The confidence file that goes with `height_path` (same folder, "_confidence" before the extension).
std::string ConfidencePathFor(const std::string& height_path);

// Writes both files. InvalidInput when the path does not end in .tif/.tiff;
// Failed when a file cannot be written.
Status SaveDepthMapTiff(const DepthMap& map, const std::string& height_path);

// Z_c (µm) per pixel at the sweep's offset 0, W + best_focus_z_um − h, for a
// consumer that needs a depth everywhere (the servo's `height_map` file):
// masked pixels take the median Z_c of the measured ones; *filled counts
// them. InvalidInput without measured pixels or W ≤ 0.
Result<cv::Mat> CameraDepthFilled(const DepthMap& map, double working_distance_um, int* filled);

}  // namespace semvs::dfd::tools
