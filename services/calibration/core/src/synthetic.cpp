#include "semvs/calibration/synthetic.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <random>
#include <string>

#include "semvs/calibration/calibrate.h"

namespace semvs::calibration {

std::vector<Pose6> ThesisPoseSet(int n, double rz_span_deg) {
  // (rz, rx, ry) in degrees: 0–40° about z, tilts 0–8°.
  static const double kTable[12][3] = {{0, 0, 0},   {10, 4, 0},  {20, 0, 6},  {30, -8, 0}, {40, 0, -5},
                                       {5, 6, 6},   {15, -3, 8}, {25, 8, -4}, {35, -6, -6}, {12, 2, -8},
                                       {28, -8, 3}, {38, 5, 5}};
  n = std::clamp(n, 1, 12);
  std::vector<Pose6> out;
  for (int i = 0; i < n; ++i) {
    Pose6 p;
    p.rz_rad = kTable[i][0] * (rz_span_deg / 40.0) * kDegToRad;
    p.rx_rad = kTable[i][1] * kDegToRad;
    p.ry_rad = kTable[i][2] * kDegToRad;
    out.push_back(p);
  }
  return out;
}

std::vector<ViewObservation> MakeSyntheticViews(const SyntheticSpec& spec,
                                                std::vector<Eigen::Isometry3d>* camera_T_pattern) {
  std::mt19937_64 rng(spec.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const auto X_w = spec.pattern.ObjectPoints();
  const Eigen::Vector3d centre((spec.pattern.cols - 1) * spec.pattern.square_um / 2,
                               (spec.pattern.rows - 1) * spec.pattern.square_um / 2, 0);
  std::vector<ViewObservation> views;
  if (camera_T_pattern) camera_T_pattern->clear();
  for (size_t i = 0; i < spec.orientations.size(); ++i) {
    Eigen::Isometry3d T = spec.orientations[i].ToIsometry();
    T.translation().setZero();
    // Pattern centre near the optical axis, offset by up to half a square.
    const double dx = 0.5 * spec.pattern.square_um * std::sin(1.7 * i);
    const double dy = 0.5 * spec.pattern.square_um * std::cos(2.3 * i);
    T.translation() = Eigen::Vector3d(dx, dy, spec.depth_um) - T.linear() * centre;
    const Eigen::AngleAxisd aa(T.linear());
    const auto proj = ProjectPoints(spec.model, spec.truth, aa.angle() * aa.axis(), T.translation(), X_w);
    ViewObservation v;
    v.name = "synthetic " + std::to_string(i);
    v.width = spec.width;
    v.height = spec.height;
    v.pattern = spec.pattern;
    for (size_t k = 0; k < proj.size(); ++k) {
      if (!proj[k].allFinite() || proj[k].x() < 2 || proj[k].y() < 2 || proj[k].x() > spec.width - 3 ||
          proj[k].y() > spec.height - 3)
        continue;
      v.object_um.push_back(X_w[k]);
      v.image_px.push_back(proj[k] + spec.noise_px * Eigen::Vector2d(noise(rng), noise(rng)));
    }
    views.push_back(std::move(v));
    if (camera_T_pattern) camera_T_pattern->push_back(T);
  }
  return views;
}

}  // namespace semvs::calibration
