#pragma once
// Synthetic corner observations with known parameters (tests, benchmarks),
// and the pose set of the thesis's experiments (§2.6).
#include <cstdint>
#include <vector>

#include "semvs/calibration/model.h"
#include "semvs/calibration/pattern.h"
#include "semvs/common/pose.h"

namespace semvs::calibration {

// n stage orientations like §2.6: rotations about z from 0° to 40° and tilts
// (about x and y, mixed signs) from 0° to 8°; translation 0. n in [1, 12].
// `rz_span_deg` < 40 scales the rotations about z into [0, span] (a
// SmarPod-like hexapod has ±15° in θz, Table 5.1).
std::vector<Pose6> ThesisPoseSet(int n, double rz_span_deg = 40);

struct SyntheticSpec {
  ProjectionModel model = ProjectionModel::kParallel;
  Intrinsics truth;
  PatternSpec pattern{9, 7, 10.0};
  int width = 512, height = 512;
  double depth_um = 10000;   // Z_c of the pattern centre (enters the perspective model only)
  double noise_px = 0;       // Gaussian corner noise per axis
  uint64_t seed = 1;
  std::vector<Pose6> orientations = ThesisPoseSet(8);  // rotation part used; pattern centred
};

// Projects the pattern at each orientation (pattern centre on the optical
// axis, shifted by a few squares from view to view), drops corners outside
// the frame and adds noise. `camera_T_pattern` (optional) gets the truth poses.
std::vector<ViewObservation> MakeSyntheticViews(const SyntheticSpec& spec,
                                                std::vector<Eigen::Isometry3d>* camera_T_pattern = nullptr);

}  // namespace semvs::calibration
