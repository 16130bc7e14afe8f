#pragma once
// Multi-image non-linear calibration (thesis §2.5): a linear initialisation
// (Zhang-style for the perspective model, an orthographic factorisation for
// the parallel one), then a joint Levenberg-Marquardt refinement (Ceres) of
// the intrinsics ξ and one pose per view minimising eq. 2.26,
//   E = Σ_views Σ_points ‖x_p(r_i, ξ) − x_p*‖².
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <ceres/rotation.h>
#include <string>
#include <vector>

#include "semvs/calibration/model.h"
#include "semvs/calibration/pattern.h"
#include "semvs/common/pose.h"
#include "semvs/common/status.h"

namespace semvs::calibration {

enum class RobustLoss { kNone, kHuber, kCauchy };

struct CalibrationOptions {
  ProjectionModel model = ProjectionModel::kParallel;
  DistortionTerms distortion;
  int min_views = 3;
  int min_points_per_view = 6;
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale_px = 1.0;        // where the robust loss bends
  int max_iterations = 200;
  double function_tolerance = 1e-10;
  double parameter_tolerance = 1e-10;
  double gradient_tolerance = 1e-14;
  bool compute_covariance = true;
  // Ceres' pseudo-inverse threshold for the covariance (DENSE_SVD): singular
  // values below this times the largest count as null directions. In (0, 1).
  double covariance_min_reciprocal_condition = 1e-14;
  // Perspective initialisation falls back to this pattern depth when the
  // views are too close to affine for Zhang's method (high magnification):
  // there p and Z are not separable (thesis Table 2.1/2.2) and only p/Z is.
  double perspective_depth_guess_um = 10000;
  // All views whose linear (affine) parts differ by less than this (relative,
  // up to the chessboard's own symmetries) count as one: calibration refused.
  double min_view_difference = 2e-3;
  int num_threads = 1;

  bool IsValid(std::string* why) const;
};

struct ViewResult {
  std::string name;
  int points = 0;
  double rms_px = 0;   // sqrt(mean ‖e‖²) over this view's corners
  double max_px = 0;
  // camera_T_pattern. With the parallel model z_um is not estimated (0):
  // depth is unobservable (eq. 2.35, third column null).
  Pose6 camera_T_pattern;
  bool depth_estimated = false;
};

struct CalibrationResult {
  ProjectionModel model = ProjectionModel::kParallel;
  DistortionTerms distortion;
  Intrinsics initial;          // the linear initialisation
  Intrinsics intrinsics;       // refined
  // Standard deviations from the covariance (0 for terms not estimated).
  Intrinsics stddev;
  // Covariance of the estimated intrinsics only, in the order of
  // `estimated` (indices into IntrinsicIndex), scaled by the residual
  // variance σ² = 2·cost / (residuals − parameters).
  std::vector<int> estimated;
  Eigen::MatrixXd covariance;
  bool covariance_ok = false;
  std::string covariance_note;
  double rms_px = 0;           // sqrt(mean ‖e‖²) over all corners (cv::calibrateCamera's figure)
  double initial_rms_px = 0;
  int points = 0;
  std::vector<ViewResult> views;
  int iterations = 0;
  double solve_ms = 0;         // initialisation + refinement + covariance
  std::string termination;     // Ceres' summary line
  bool depth_observable = false;
  std::string notes;           // observability remarks (parallel depth, p/Z ambiguity)
  int width = 0, height = 0;
};

// Calibrates from corner observations. Refuses (no result) on: bad options,
// fewer than `min_views` usable views, views with too few points, mixed
// image sizes, all views identical, a failed initialisation or a solve that
// does not converge to finite values.
Result<CalibrationResult> Calibrate(const std::vector<ViewObservation>& views, const CalibrationOptions& options);

// The reprojection residual of one corner, the autodiff functor behind the
// solver (exposed for the Jacobian tests). Parameter blocks: ξ (8, layout
// IntrinsicIndex) and the view's pose r = (δ, c_t_w) (6: a rotation
// correction as angle-axis in rad, then translation; the minimal
// representation of §2.5.1).
struct ReprojectionResidual {
  // The solver works on scaled parameters (ξ_k = xi_scale_k · ξ'_k, t = t_scale · t')
  // so that every Jacobian column has a comparable size: LM steps and the
  // covariance's rank test then see the geometry, not the units (k1 in µm⁻²
  // next to p in px/µm). Scales of 1 give the plain model.
  // The rotation is a correction δ (angle-axis) of a fixed reference R0 (the
  // view's initial rotation): c_R_w = exp(δ)·R0. δ stays near 0, away from
  // the angle-axis chart's bad region (the camera looks down the stage's −z,
  // so poses sit near a 180° rotation, where LM on a raw angle-axis stalled).
  ReprojectionResidual(ProjectionModel model, const Eigen::Vector3d& X_w, const Eigen::Vector2d& observed_px,
                       const std::array<double, kNumIntrinsics>& xi_scale = UnitScale(), double t_scale = 1.0,
                       const Eigen::Matrix3d& R0 = Eigen::Matrix3d::Identity())
      : model_(model), X_w_(X_w), R0_X_w_(R0 * X_w), observed_px_(observed_px), xi_scale_(xi_scale),
        t_scale_(t_scale) {}
  static std::array<double, kNumIntrinsics> UnitScale() {
    std::array<double, kNumIntrinsics> s;
    s.fill(1.0);
    return s;
  }

  template <typename T>
  bool operator()(const T* xi, const T* pose, T* residual) const;

  static constexpr int kResiduals = 2;
  ProjectionModel model_;
  Eigen::Vector3d X_w_;
  Eigen::Vector3d R0_X_w_;
  Eigen::Vector2d observed_px_;
  std::array<double, kNumIntrinsics> xi_scale_;
  double t_scale_;
};

// Projects pattern points with the given model, intrinsics and pose (the
// forward model of the solver; used by tests and the synthetic generator).
std::vector<Eigen::Vector2d> ProjectPoints(ProjectionModel model, const Intrinsics& xi,
                                           const Eigen::Vector3d& angle_axis, const Eigen::Vector3d& t_um,
                                           const std::vector<Eigen::Vector3d>& X_w);

template <typename T>
bool ReprojectionResidual::operator()(const T* xi, const T* pose, T* residual) const {
  const T R0_X_w[3] = {T(R0_X_w_.x()), T(R0_X_w_.y()), T(R0_X_w_.z())};
  T X_c[3];
  ceres::AngleAxisRotatePoint(pose, R0_X_w, X_c);  // c_R_w X_w = exp(δ) R0 X_w
  for (int k = 0; k < 3; ++k) X_c[k] += t_scale_ * pose[3 + k];
  T x, y;
  if (!Normalize(model_, X_c, &x, &y)) return false;  // behind the projection centre
  T xi_unscaled[kNumIntrinsics];
  for (int k = 0; k < kNumIntrinsics; ++k) xi_unscaled[k] = xi_scale_[k] * xi[k];
  T uv[2];
  DistortAndScale(xi_unscaled, x, y, uv);
  residual[0] = uv[0] - T(observed_px_.x());  // e = x_p(r, ξ) − x_p* (eq. 2.20)
  residual[1] = uv[1] - T(observed_px_.y());
  return true;
}

}  // namespace semvs::calibration
