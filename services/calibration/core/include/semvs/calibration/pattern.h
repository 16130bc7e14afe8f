#pragma once
// Calibration patterns and per-view observations.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "semvs/common/status.h"

namespace semvs::calibration {

// A chessboard with `cols` x `rows` *inner* corners (OpenCV's convention) and
// squares of side `square_um`. CLI form: "chessboard:COLSxROWS:SQUARE_UM".
struct PatternSpec {
  int cols = 0;
  int rows = 0;
  double square_um = 0;

  bool IsValid(std::string* why) const;
  static Result<PatternSpec> Parse(const std::string& text);
  std::string ToString() const;
  // Inner corners in the pattern frame (µm, z = 0), row-major: index r*cols + c
  // is at (c·square, r·square, 0).
  std::vector<Eigen::Vector3d> ObjectPoints() const;
};

// The multi-scale rig of thesis Fig. 2.5: nested chessboards whose squares are
// 25, 10, 5, 2 and 1 µm. Which one a view shows depends on the magnification;
// detection takes them all as candidates.
std::vector<PatternSpec> MultiScaleRig(int cols = 9, int rows = 7);

// Per-view quality figures measured at detection time.
struct ViewQuality {
  double square_px = 0;         // median corner spacing in the image
  double homography_rms_px = 0; // residual of a plane-to-image homography fit
  double sharpness_px = 0;      // cv::estimateChessboardSharpness: edge rise width (-1: not measurable)
  double contrast = 0;          // mean (max − min) brightness around the corners (-1: not measurable)
  double min_border_px = 0;     // closest corner to the image border
};

// The corners one view gives to the calibration: object points (pattern frame,
// µm, z = 0) and their detected image positions (px), in matching order.
struct ViewObservation {
  std::string name;
  int width = 0, height = 0;
  PatternSpec pattern;
  std::vector<Eigen::Vector3d> object_um;
  std::vector<Eigen::Vector2d> image_px;
  ViewQuality quality;
};

}  // namespace semvs::calibration
