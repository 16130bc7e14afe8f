#pragma once
// Hand-eye moves on the embedded simulator (target semvs_calibration_sim):
// from a base stage pose the stage is moved by HandEyeMoveSet, a frame is
// rendered at each pose and registered against the base frame — the same
// procedure the service drives through the stage and imaging topics. The
// move lengths come from the nominal pixel size (the magnification setting,
// ColumnState::PixelsPerUm), never from the simulator's truth.
#include <string>
#include <vector>

#include "semvs/calibration/hand_eye.h"
#include "semvs/imaging/sim.h"

namespace semvs::calibration {

struct HandEyeCaptureOptions {
  double xy_move_px = 80;   // in-plane move length, in nominal pixels
  double z_move_px = 80;    // z move length, in nominal pixel sizes (µm = px / p_nominal)
  uint64_t seed = 1;
  bool noise_free = false;
  RegistrationOptions registration;
  bool IsValid(std::string* why) const;
};

struct HandEyeCapture {
  std::vector<HandEyeMove> moves;     // registered moves
  std::vector<std::string> rejected;  // "move i: reason" for frames that did not register
  double nominal_px_per_um = 0;
  double xy_move_um = 0, z_move_um = 0;
  double render_ms = 0, register_ms = 0;
};

// Move lengths (µm) from the options and a nominal pixel size.
void HandEyeMoveLengths(const HandEyeCaptureOptions& options, double nominal_px_per_um, double* xy_um,
                        double* z_um);

// Renders the base pose and each moved pose (noisy with `seed` unless
// noise_free) and registers each against the base.
Result<HandEyeCapture> CaptureHandEyeMoves(const sim::Microscope& microscope, const sim::ColumnState& column,
                                           const Pose6& base_pose, const HandEyeCaptureOptions& options);

}  // namespace semvs::calibration
