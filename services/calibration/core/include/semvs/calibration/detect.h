#pragma once
// Chessboard corner detection with per-view quality checks (thesis §2.6 uses
// OpenCV's chessboard detector; so do we, to sub-pixel).
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "semvs/calibration/pattern.h"
#include "semvs/common/status.h"

namespace semvs::calibration {

struct DetectOptions {
  // Sector-based detector (cv::findChessboardCornersSB, sub-pixel by design)
  // allowing a board larger than the pattern (partly outside the frame: the
  // multi-scale rig at whatever scale is visible). Falls back to the classic
  // detector when it finds nothing. Corners are then refined with
  // cv::cornerSubPix.
  bool allow_larger = true;
  bool classic_fallback = true;
  int subpix_window_px = 5;           // largest half-size of the cornerSubPix window (0.3 square)
  // Quality checks; a view failing one is refused with the reason.
  int min_corners = 12;
  double min_square_px = 8;           // smaller squares: corners unreliable
  double max_homography_rms_px = 2.0; // grid not planar-consistent: bad detection
  double max_sharpness_px = 8.0;      // edge rise width: too blurred
  double min_contrast = 15;           // grey levels between black and white squares
  double min_border_px = 2;           // corners touching the border are biased

  bool IsValid(std::string* why) const;
};

// Detects one of the candidate patterns in a mono8 image. `candidates` differ
// in square size only when the rig is multi-scale; then the scale is chosen as
// the one whose square, at the nominal `nominal_px_per_um` (> 0: e.g. from the
// microscope's magnification setting), is closest to the measured spacing.
// With several candidates and no nominal scale the choice is ambiguous: error.
// With a nominal scale, squares more than 1.5x off the prediction are refused
// (another field of the rig, or a foreign pattern).
Result<ViewObservation> DetectChessboard(const cv::Mat& image, const std::vector<PatternSpec>& candidates,
                                         const DetectOptions& options, double nominal_px_per_um = 0,
                                         const std::string& name = "");

}  // namespace semvs::calibration
