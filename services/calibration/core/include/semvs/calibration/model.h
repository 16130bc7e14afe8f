#pragma once
// SEM projection models of thesis §2.3 with the distortion terms of §2.4,
// written in the explicit form of ERRATA.md (distortion is a function of the
// *undistorted* normalized coordinates, so projection needs no iteration).
//
// Frames and units: a pattern point X_w (µm, pattern plane z_w = 0) maps to
// the camera frame by X_c = c_R_w X_w + c_t_w (µm). Normalized undistorted
// coordinates (x, y):
//   parallel    (eq. 2.10): x = X_c,       y = Y_c        [µm]
//   perspective (eq. 2.5):  x = X_c / Z_c, y = Y_c / Z_c  [dimensionless]
// Distortion (explicit form of eq. 2.16 and 2.18), r² = x² + y²:
//   x_d = x + k1·x·r² + s1·(x²y + y³)
//   y_d = y + k1·y·r² + s2·(x³ + x·y²)
// Pixel coordinates (eq. 2.15, 2.17; for parallel, 2.11 with the image centre):
//   u = u0 + p_x·x_d + γ·y_d
//   v = v0 + p_y·y_d
// p_x, p_y are px/µm with the parallel model and px (focal length in pixels)
// with the perspective one; k1, s1, s2 are in (unit of x)^-2, γ in px/(unit of x).
// With the parallel model u0, v0 are not separable from the translation
// (PHYSICS.md) and stay fixed at the image centre ((w-1)/2, (h-1)/2); Z_c does
// not enter the projection at all, so the depth of the pattern is unobservable.
#include <Eigen/Core>
#include <array>
#include <string>

#include "semvs/common/status.h"

namespace semvs::calibration {

enum class ProjectionModel { kParallel, kPerspective };

const char* ToString(ProjectionModel model);
Result<ProjectionModel> ParseProjectionModel(const std::string& text);

// Which optional distortion terms are estimated (the others are held at 0).
struct DistortionTerms {
  bool radial = false;  // k1 (eq. 2.16)
  bool skew = false;    // γ (eq. 2.17)
  bool spiral = false;  // s1, s2 (eq. 2.18)

  bool any() const { return radial || skew || spiral; }
  // "radial,skew,spiral" (any subset, any order; "" or "none" = no terms).
  static Result<DistortionTerms> Parse(const std::string& text);
  std::string ToString() const;  // "radial,skew" or "none"
};

// Layout of the intrinsic parameter block ξ (always 8 doubles; terms that a
// model does not estimate are held constant by the solver).
enum IntrinsicIndex : int { kPx = 0, kPy, kU0, kV0, kK1, kSkew, kS1, kS2, kNumIntrinsics };
const char* IntrinsicName(int index);  // "px", "py", "u0", "v0", "k1", "skew", "s1", "s2"

struct Intrinsics {
  double px = 0, py = 0;   // px/µm (parallel) or px (perspective)
  double u0 = 0, v0 = 0;   // px
  double k1 = 0, skew = 0, s1 = 0, s2 = 0;

  std::array<double, kNumIntrinsics> AsArray() const;
  static Intrinsics FromArray(const double* xi);
  bool AllFinite() const;
};

// The projection of a point given in normalized undistorted coordinates
// (x, y) with intrinsics ξ (layout IntrinsicIndex). Templated for autodiff.
template <typename T>
void DistortAndScale(const T* xi, const T& x, const T& y, T* uv) {
  const T r2 = x * x + y * y;
  const T xd = x + xi[kK1] * x * r2 + xi[kS1] * (x * x * y + y * y * y);
  const T yd = y + xi[kK1] * y * r2 + xi[kS2] * (x * x * x + x * y * y);
  uv[0] = xi[kU0] + xi[kPx] * xd + xi[kSkew] * yd;
  uv[1] = xi[kV0] + xi[kPy] * yd;
}

// Normalized undistorted coordinates of a camera-frame point (eq. 2.5 / 2.10).
// Returns false for a perspective point at or behind the projection centre.
template <typename T>
bool Normalize(ProjectionModel model, const T* X_c, T* x, T* y) {
  if (model == ProjectionModel::kParallel) {
    *x = X_c[0];
    *y = X_c[1];
    return true;
  }
  if (!(X_c[2] > T(0))) return false;
  *x = X_c[0] / X_c[2];
  *y = X_c[1] / X_c[2];
  return true;
}

// ∂(u, v)/∂ξ at normalized point (x, y): the explicit-model counterpart of
// eq. 2.34 (perspective) and 2.37 (parallel; its u0, v0 columns are unused).
// Differs from the printed 2.34 only where the implicit form differentiated
// ũ = u − u0 (the u0, v0 columns become identity) and through the k1 cross
// terms of p_x, p_y, γ.
Eigen::Matrix<double, 2, kNumIntrinsics> IntrinsicsJacobian(const Intrinsics& xi, double x, double y);

// Largest displacement (px) that the distortion terms of `xi` cause over the
// image rectangle [0, w) x [0, h) (sampled on its border and a grid): an
// interpretable size for k1, γ, s1, s2, whose units depend on the model.
double MaxDistortionPx(ProjectionModel model, const Intrinsics& xi, int width, int height);

}  // namespace semvs::calibration
