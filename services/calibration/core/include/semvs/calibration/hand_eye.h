#pragma once
// Hand-eye calibration of the camera-to-stage rotation and the pixel size
// from known relative stage moves and the image motion they produce.
//
// Model (parallel projection, thesis §2.3.2, eq. 2.10; PHYSICS.md "Frames"):
// a stage translation Δt (µm, stage frame F_F) moves every sample point by
// Δt, so with X_c = c_R_F X_F + c_t_F and u = u0 + p_x X_c, v = v0 + p_y Y_c
// the whole image shifts by
//
//     Δm = D · P · c_R_F · Δt,     D = diag(p_x, p_y),  P = [I₂ 0]      (H.1)
//
// independently of the start pose, the relief and u0, v0. Moves along x, y
// and z of the stage give the first two rows of c_R_F (the third follows),
// hence all three angles: in-plane moves give the rotation about the beam,
// z moves give the tilt of the beam against the stage's z axis. The depth
// (c_t_F) is not observable with this model and is not estimated.
//
// Fit: linear least squares of the 2×3 map Δm = A Δt, the nearest rotation
// to the rows of A (SVD), then Gauss–Newton over (δ ∈ so(3), p_x, p_y) with
// c_R_F ← c_R_F · Exp(δ), dropping moves whose leave-one-out residual is an
// outlier (a mis-registered frame).
// Uncertainty: σ² = SSR / (2n − 5), Cov = σ² (JᵀJ)⁻¹ over (δ, p_x, p_y); δ is
// a rotation about the stage frame's axes (rad).
//
// Usage:
//   auto moves = HandEyeMoveSet(xy_um, z_um);              // what the stage does
//   for each move: shift = RegisterTranslation(base, moved)  // what the image did
//   auto r = EstimateHandEye({{move, shift}, ...});
//   r->camera_R_stage, r->px_per_um, r->Covariance()
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/pose.h"
#include "semvs/common/status.h"

namespace semvs::calibration {

// One relative stage move and the image motion measured for it.
struct HandEyeMove {
  Eigen::Vector3d stage_move_um = Eigen::Vector3d::Zero();  // Δt in F_F (encoder or commanded)
  Eigen::Vector2d image_shift_px = Eigen::Vector2d::Zero(); // Δm: content moved by this (u right, v down)
  std::string name;
};

struct HandEyeOptions {
  int min_moves = 6;
  // Smallest eigenvalue / largest of Σ Δt Δtᵀ: below it the moves do not span
  // the three stage axes (e.g. no z move: the beam's tilt is unobservable).
  double min_move_spread = 0.05;
  double min_move_um = 1e-3;           // shorter moves carry no direction
  int max_iterations = 20;
  // The move with the worst leave-one-out residual is dropped while that
  // residual exceeds max(outlier_floor_px, outlier_sigmas × the residual σ of
  // the fit without it), keeping at least min_moves.
  double outlier_floor_px = 0.5;
  double outlier_sigmas = 6.0;

  bool IsValid(std::string* why) const;
};

struct HandEyeResult {
  Eigen::Matrix3d camera_R_stage = Eigen::Matrix3d::Identity();  // c_R_F
  Eigen::Vector2d px_per_um = Eigen::Vector2d::Zero();           // p_x, p_y (pixels per µm)
  // Over (δx, δy, δz [rad, stage axes], p_x, p_y [px/µm]), row-major 5×5.
  Eigen::Matrix<double, 5, 5> covariance = Eigen::Matrix<double, 5, 5>::Zero();
  double rms_px = 0;                 // residual of (H.1) over the used moves
  double max_px = 0;
  double skew_rad = 0;               // angle between the rows of A minus 90° (0 ideally)
  int moves_used = 0;
  std::vector<std::string> rejected; // "name: residual r px" of dropped moves

  // 1-σ of each stage-axis rotation (deg) and of the pixel sizes.
  Eigen::Vector3d RotationSigmaDeg() const;
  Eigen::Vector2d PxPerUmSigma() const;
  // camera_T_stage with this rotation and the nominal translation (the stage
  // origin stays at `nominal`'s camera point; depth is not observable).
  Eigen::Isometry3d CameraTStage(const Eigen::Isometry3d& nominal) const;
};

// Fits (H.1). Refuses (InvalidInput) fewer than min_moves moves, non-finite
// input, moves shorter than min_move_um, moves that do not span the stage
// axes; Failed when the fit does not converge to a finite rotation.
Result<HandEyeResult> EstimateHandEye(const std::vector<HandEyeMove>& moves, const HandEyeOptions& options = {});

// The relative move set: ±x, ±y, the four diagonals (±xy_um each axis) and
// ±z (z_um): 10 moves, both signs so the defocus of the z moves is symmetric.
std::vector<Eigen::Vector3d> HandEyeMoveSet(double xy_um, double z_um);

// The rotation between two rotations, in degrees (geodesic angle of aᵀb).
double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// The rotation error of `estimate` against `nominal` as the simulator writes
// camera_T_stage_error: c_R_F = nominal · error, error as Pose6 angles (rad).
Pose6 RotationErrorVsNominal(const Eigen::Matrix3d& nominal, const Eigen::Matrix3d& estimate);

// ---- registration ----

struct RegistrationOptions {
  double max_shift_fraction = 0.35;  // |shift| per axis, share of the frame
  double min_correlation = 0.6;      // ECC correlation coefficient at the end
  double min_texture_sd = 2.0;       // grey levels, after a σ = 2 px blur (noise alone stays below)
  int ecc_iterations = 100;
  double ecc_epsilon = 1e-5;         // px
  int gauss_filter_px = 5;           // ECC pre-smoothing (odd, 0 = off)
  bool IsValid(std::string* why) const;
};

struct Registration {
  Eigen::Vector2d shift_px = Eigen::Vector2d::Zero();  // moved(x + shift) = reference(x)
  double correlation = 0;                              // ECC ρ at the end (0..1)
  double phase_peak = 0;                               // normalised phase-correlation peak (0..1)
};

// Translation between two frames of the same size: phase correlation
// (zero-padded, border taper) for the integer shift, then ECC (cv::findTransformECC, translation)
// for the sub-pixel one. Refuses different sizes, flat images (no texture),
// a shift beyond max_shift_fraction, or a final correlation below the bound.
Result<Registration> RegisterTranslation(const cv::Mat& reference, const cv::Mat& moved,
                                         const RegistrationOptions& options = {});

}  // namespace semvs::calibration
