#pragma once
// Warp functions w(x, u) of template registration (thesis §7.2.2).
//
// A warp maps a template point x (pixels, relative to the template centre) to
// an image point (pixels, image coordinates). Every warp here is a group of
// 3x3 matrices, so the inverse-compositional update W <- W o W(du)^-1 is exact:
//
//   translation  u = (tx, ty)                 M = [1 0 tx; 0 1 ty; 0 0 1]
//   rigid        u = (theta, tx, ty)          M = [R t; 0 1]            (eq. 7.7, s = 1)
//   similarity   u = (s, theta, tx, ty)       M = [sR t; 0 1]           (eq. 7.7)
//   affine       u = (a0..a5)                 M = [1+a0 a2 a4; a1 1+a3 a5; 0 0 1]
//   homography   u = (h0..h7)                 M = [1+h0 h2 h4; h1 1+h3 h5; h6 h7 1]  (eq. 7.9)
//
// "sRt" in the CLI is `rigid` (s fixed to 1, as in the thesis at a fixed
// magnification) or `similarity` (with scale). Angles in radians.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "semvs/common/status.h"

namespace semvs::tracker {

enum class WarpKind { kTranslation, kRigid, kSimilarity, kAffine, kHomography };

constexpr int kMaxWarpParams = 8;
using WarpParams = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWarpParams, 1>;
using WarpJacobian = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxWarpParams>;

int NumParams(WarpKind kind);
const char* ToString(WarpKind kind);
// Accepts translation | rigid | srt (= rigid) | srt-scale | similarity | affine | homography.
Result<WarpKind> ParseWarpKind(const std::string& text);

// A warp value: its kind and parameters u (see the table above).
class Warp {
 public:
  explicit Warp(WarpKind kind = WarpKind::kTranslation);  // identity
  Warp(WarpKind kind, const WarpParams& params);
  static Warp FromMatrix(WarpKind kind, const Eigen::Matrix3d& M);
  // A pure translation (tx, ty) of the given kind.
  static Warp Translation(WarpKind kind, double tx_px, double ty_px);

  WarpKind kind() const { return kind_; }
  const WarpParams& params() const { return params_; }
  Eigen::Matrix3d Matrix() const;

  // w(x, u).
  Eigen::Vector2d Apply(const Eigen::Vector2d& x) const;
  // dw(x, u)/du at the current u (2 x NumParams). For the similarity this is
  // the re-derivation of eq. 7.8 with scale (ERRATA §7.2.2):
  //   dw/ds     = R x
  //   dw/dtheta = s (-x sin - y cos, x cos - y sin)
  //   dw/dt     = I
  // and for the homography the full form of eq. 7.10 (divided by the
  // denominator h6 x + h7 y + 1, which eq. 7.10 takes as 1).
  WarpJacobian Jacobian(const Eigen::Vector2d& x) const;

  Warp Compose(const Warp& rhs) const;   // this o rhs
  Warp Inverse() const;
  // Same warp seen at a pyramid level with coordinates scaled by `scale`
  // (x_L = scale x_0, u_L = scale u_0): M_L = S M S^-1.
  Warp Rescaled(double scale) const;

  Eigen::Vector2d translation() const;   // image position of the template centre
  double rotation_rad() const;           // angle of the linear part (all kinds)
  double scale() const;                  // sqrt(det) of the linear part
  bool AllFinite() const;

 private:
  WarpKind kind_;
  WarpParams params_;
};

}  // namespace semvs::tracker
