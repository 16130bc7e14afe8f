#pragma once
// Stage pose sets for calibrating on a multi-scale rig (thesis §2.6, Fig. 2.5):
// choose the chessboard field that suits the magnification, bring it under
// the beam, then rotate about z (0–40°) and tilt (0–8°) about its centre.
// Pure geometry: used by the simulator runs and by the service, which sends
// the same poses to the stage.
#include <vector>

#include "semvs/calibration/pattern.h"
#include "semvs/common/pose.h"
#include "semvs/common/status.h"

namespace semvs::calibration {

struct RigFieldSpec {
  double square_um = 0;
  int squares_x = 0, squares_y = 0;       // squares (inner corners = squares − 1)
  double centre_x_um = 0, centre_y_um = 0; // in the stage's plate frame
  PatternSpec Pattern() const { return {squares_x - 1, squares_y - 1, square_um}; }
};

struct FieldChoiceOptions {
  double min_square_px = 12;   // smaller squares give poor corners
  double max_fill = 0.92;      // field diagonal (rotated anywhere) within this share of the short side
  bool IsValid(std::string* why) const;
};

// The field with the largest squares whose diagonal fits in the frame at
// `px_per_um` (nominal), or — when none fits whole — the smallest with
// squares of at least min_square_px (then partly outside the frame at some
// rotations: the detector takes whatever grid is visible).
Result<RigFieldSpec> ChooseRigField(const std::vector<RigFieldSpec>& fields, double px_per_um, int width,
                                    int height, const FieldChoiceOptions& options = {});

// Stage poses (plate frame to stage base, R = Rz Ry Rx) that put the field's
// centre on the beam axis (stage origin) and orient it like
// ThesisPoseSet(n, rz_span_deg).
std::vector<Pose6> RigStagePoses(const RigFieldSpec& field, int n, double rz_span_deg = 40);

}  // namespace semvs::calibration
