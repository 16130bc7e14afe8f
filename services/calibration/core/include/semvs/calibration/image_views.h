#pragma once
// Calibration views from image files (a directory of chessboard images).
#include <string>
#include <vector>

#include "semvs/calibration/detect.h"

namespace semvs::calibration {

struct ImageViews {
  std::vector<ViewObservation> views;
  std::vector<std::string> rejected;  // "file: reason"
  std::vector<std::string> files;     // every file tried, sorted
  double detect_ms = 0;
};

// Detects the pattern in every image of `dir` whose name matches `glob`
// (fnmatch; default: common image extensions), sorted by name. Fails when the
// directory is missing or holds no matching image; files where the pattern is
// not found are listed in `rejected`.
Result<ImageViews> LoadImageViews(const std::string& dir, const std::string& glob,
                                  const std::vector<PatternSpec>& candidates, const DetectOptions& options,
                                  double nominal_px_per_um = 0);

}  // namespace semvs::calibration
