#include "semvs/tracker/warp.h"

#include <cmath>

#include "semvs/common/check.h"

namespace semvs::tracker {

int NumParams(WarpKind kind) {
  switch (kind) {
    case WarpKind::kTranslation: return 2;
    case WarpKind::kRigid: return 3;
    case WarpKind::kSimilarity: return 4;
    case WarpKind::kAffine: return 6;
    case WarpKind::kHomography: return 8;
  }
  return 0;
}

const char* ToString(WarpKind kind) {
  switch (kind) {
    case WarpKind::kTranslation: return "translation";
    case WarpKind::kRigid: return "rigid";
    case WarpKind::kSimilarity: return "similarity";
    case WarpKind::kAffine: return "affine";
    case WarpKind::kHomography: return "homography";
  }
  return "?";
}

Result<WarpKind> ParseWarpKind(const std::string& text) {
  if (text == "translation") return WarpKind::kTranslation;
  if (text == "rigid" || text == "srt") return WarpKind::kRigid;
  if (text == "similarity" || text == "srt-scale") return WarpKind::kSimilarity;
  if (text == "affine") return WarpKind::kAffine;
  if (text == "homography") return WarpKind::kHomography;
  return InvalidInput("unknown warp '" + text +
                      "' (translation | srt | srt-scale | similarity | affine | homography)");
}

Warp::Warp(WarpKind kind) : kind_(kind), params_(WarpParams::Zero(NumParams(kind))) {
  if (kind == WarpKind::kSimilarity) params_(0) = 1.0;
}

Warp::Warp(WarpKind kind, const WarpParams& params) : kind_(kind), params_(params) {
  SEMVS_THROW_UNLESS(params.size() == NumParams(kind),
                     ToString(kind) << " warp needs " << NumParams(kind) << " parameters, got "
                                    << params.size());
}

Warp Warp::Translation(WarpKind kind, double tx_px, double ty_px) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  M(0, 2) = tx_px;
  M(1, 2) = ty_px;
  return FromMatrix(kind, M);
}

Eigen::Matrix3d Warp::Matrix() const {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  const WarpParams& u = params_;
  switch (kind_) {
    case WarpKind::kTranslation:
      M(0, 2) = u(0);
      M(1, 2) = u(1);
      break;
    case WarpKind::kRigid: {
      const double c = std::cos(u(0)), s = std::sin(u(0));
      M << c, -s, u(1), s, c, u(2), 0, 0, 1;
      break;
    }
    case WarpKind::kSimilarity: {
      const double c = u(0) * std::cos(u(1)), s = u(0) * std::sin(u(1));
      M << c, -s, u(2), s, c, u(3), 0, 0, 1;
      break;
    }
    case WarpKind::kAffine:
      M << 1 + u(0), u(2), u(4), u(1), 1 + u(3), u(5), 0, 0, 1;
      break;
    case WarpKind::kHomography:
      M << 1 + u(0), u(2), u(4), u(1), 1 + u(3), u(5), u(6), u(7), 1;
      break;
  }
  return M;
}

Warp Warp::FromMatrix(WarpKind kind, const Eigen::Matrix3d& M_in) {
  // Projects M onto the warp's group (exact when M is already in it).
  Eigen::Matrix3d M = M_in / M_in(2, 2);
  WarpParams u(NumParams(kind));
  switch (kind) {
    case WarpKind::kTranslation:
      u << M(0, 2), M(1, 2);
      break;
    case WarpKind::kRigid:
      u << std::atan2(M(1, 0) - M(0, 1), M(0, 0) + M(1, 1)), M(0, 2), M(1, 2);
      break;
    case WarpKind::kSimilarity: {
      const double a = 0.5 * (M(0, 0) + M(1, 1)), b = 0.5 * (M(1, 0) - M(0, 1));
      u << std::hypot(a, b), std::atan2(b, a), M(0, 2), M(1, 2);
      break;
    }
    case WarpKind::kAffine:
      u << M(0, 0) - 1, M(1, 0), M(0, 1), M(1, 1) - 1, M(0, 2), M(1, 2);
      break;
    case WarpKind::kHomography:
      u << M(0, 0) - 1, M(1, 0), M(0, 1), M(1, 1) - 1, M(0, 2), M(1, 2), M(2, 0), M(2, 1);
      break;
  }
  return Warp(kind, u);
}

Eigen::Vector2d Warp::Apply(const Eigen::Vector2d& x) const {
  const Eigen::Vector3d y = Matrix() * x.homogeneous();
  return y.hnormalized();
}

WarpJacobian Warp::Jacobian(const Eigen::Vector2d& p) const {
  const double x = p.x(), y = p.y();
  const WarpParams& u = params_;
  WarpJacobian J(2, NumParams(kind_));
  switch (kind_) {
    case WarpKind::kTranslation:
      J << 1, 0, 0, 1;
      break;
    case WarpKind::kRigid: {  // eq. 7.8
      const double c = std::cos(u(0)), s = std::sin(u(0));
      J << -x * s - y * c, 1, 0, x * c - y * s, 0, 1;
      break;
    }
    case WarpKind::kSimilarity: {  // eq. 7.8 re-derived with scale (ERRATA)
      const double c = std::cos(u(1)), s = std::sin(u(1)), k = u(0);
      J << x * c - y * s, k * (-x * s - y * c), 1, 0,  //
          x * s + y * c, k * (x * c - y * s), 0, 1;
      break;
    }
    case WarpKind::kAffine:
      J << x, 0, y, 0, 1, 0, 0, x, 0, y, 0, 1;
      break;
    case WarpKind::kHomography: {  // eq. 7.10, general denominator
      const double d = u(6) * x + u(7) * y + 1.0;
      const double wx = ((1 + u(0)) * x + u(2) * y + u(4)) / d;
      const double wy = (u(1) * x + (1 + u(3)) * y + u(5)) / d;
      J << x / d, 0, y / d, 0, 1 / d, 0, -x * wx / d, -y * wx / d,  //
          0, x / d, 0, y / d, 0, 1 / d, -x * wy / d, -y * wy / d;
      break;
    }
  }
  return J;
}

Warp Warp::Compose(const Warp& rhs) const { return FromMatrix(kind_, Matrix() * rhs.Matrix()); }

Warp Warp::Inverse() const { return FromMatrix(kind_, Matrix().inverse()); }

Warp Warp::Rescaled(double scale) const {
  const Eigen::Matrix3d S = Eigen::Vector3d(scale, scale, 1).asDiagonal();
  const Eigen::Matrix3d S_inv = Eigen::Vector3d(1 / scale, 1 / scale, 1).asDiagonal();
  return FromMatrix(kind_, S * Matrix() * S_inv);
}

Eigen::Vector2d Warp::translation() const {
  const Eigen::Matrix3d M = Matrix();
  return Eigen::Vector2d(M(0, 2), M(1, 2)) / M(2, 2);
}

double Warp::rotation_rad() const {
  const Eigen::Matrix3d M = Matrix();
  return std::atan2(M(1, 0) - M(0, 1), M(0, 0) + M(1, 1));
}

double Warp::scale() const {
  const Eigen::Matrix3d M = Matrix();
  return std::sqrt(std::abs(M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0)));
}

bool Warp::AllFinite() const { return params_.allFinite(); }

}  // namespace semvs::tracker
