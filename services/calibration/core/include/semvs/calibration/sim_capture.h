#pragma once
// Calibration views from the embedded simulator (target
// semvs_calibration_sim, which links the imaging core; the calibration core
// itself does not): the stage poses of §2.6 are rendered in-process and the
// chessboard is detected in each frame, exactly as on a microscope.
#include <string>
#include <vector>

#include "semvs/calibration/detect.h"
#include "semvs/calibration/rig.h"
#include "semvs/imaging/sim.h"

namespace semvs::calibration {

struct SimCaptureOptions {
  int views = 8;
  double rz_span_deg = 40;  // rotations about z in [0, span] (§2.6: 40°)
  uint64_t seed = 1;
  bool noise_free = false;
  // Also detect on the noise-free render of each pose: the difference is the
  // corner noise the images cause (reported as corner_noise_px).
  bool measure_corner_noise = false;
  DetectOptions detect;
  FieldChoiceOptions field;
  bool IsValid(std::string* why) const;
};

struct SimCapture {
  std::vector<ViewObservation> views;   // detected views, in pose order
  std::vector<std::string> rejected;    // "pose i: reason" for views without a usable board
  std::vector<Pose6> stage_poses;
  RigFieldSpec field;
  double truth_px_per_um = 0;           // ColumnState::PixelsPerUm()
  double corner_noise_px = 0;           // RMS (per axis) of noisy − noise-free corners, when measured
  double render_ms = 0, detect_ms = 0;
};

// Rig fields of a chessboard_rig sample (empty for other samples).
std::vector<RigFieldSpec> RigFields(const sim::Scenario& scenario);

// Renders and detects the pose set at `column`. Fails when the scenario has
// no rig; individual views that fail detection are listed in `rejected`.
Result<SimCapture> CaptureRigViews(const sim::Microscope& microscope, const sim::ColumnState& column,
                                   const SimCaptureOptions& options);

}  // namespace semvs::calibration
