#include "semvs/tracker/pose.h"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace semvs::tracker {

namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Isometry3d Exp(const Vector6d& xi) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = xi.tail<3>();
  const double th = w.norm();
  if (th > 1e-15) T.linear() = Eigen::AngleAxisd(th, w / th).toRotationMatrix();
  T.translation() = xi.head<3>();  // first order in the translation (small steps)
  return T;
}

Eigen::Isometry3d StageTransform(const Pose6& q, const Eigen::Vector3d& pivot) {
  Eigen::Isometry3d R = Eigen::Isometry3d::Identity();
  R.linear() = q.ToIsometry().linear();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(q.x_um, q.y_um, q.z_um);
  return T * Eigen::Translation3d(pivot) * R * Eigen::Translation3d(-pivot);
}

}  // namespace

bool CameraIntrinsics::IsValid(std::string* why) const {
  if (!(px > 0 && py > 0 && std::isfinite(px) && std::isfinite(py))) {
    if (why) *why = "intrinsics need px, py > 0";
    return false;
  }
  if (!std::isfinite(u0) || !std::isfinite(v0)) {
    if (why) *why = "intrinsics need finite u0, v0";
    return false;
  }
  return true;
}

Eigen::Vector2d CameraIntrinsics::Project(const Eigen::Vector3d& p) const {
  if (model == ProjectionModel::kParallel) return {u0 + px * p.x(), v0 + py * p.y()};
  return {u0 + px * p.x() / p.z(), v0 + py * p.y() / p.z()};
}

bool PoseOptions::IsValid(std::string* why) const {
  if (max_iterations < 1 || !(gain > 0 && gain <= 1) || !(pixel_std_px > 0)) {
    if (why) *why = "pose options need max_iterations >= 1, 0 < gain <= 1, pixel_std_px > 0";
    return false;
  }
  return true;
}

std::vector<Eigen::Vector3d> ObjectPoints(const std::vector<Eigen::Vector2d>& pts,
                                          const CameraIntrinsics& K, double z_ref_um) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(pts.size());
  for (const Eigen::Vector2d& x : pts) {
    if (K.model == ProjectionModel::kParallel)
      out.emplace_back(x.x() / K.px, x.y() / K.py, 0);
    else
      out.emplace_back(x.x() * z_ref_um / K.px, x.y() * z_ref_um / K.py, 0);
  }
  return out;
}

Eigen::Isometry3d ReferenceObjectPose(const Eigen::Vector2d& c, const CameraIntrinsics& K,
                                      double z_ref_um) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (K.model == ProjectionModel::kParallel)
    T.translation() << (c.x() - K.u0) / K.px, (c.y() - K.v0) / K.py, z_ref_um;
  else
    T.translation() << (c.x() - K.u0) * z_ref_um / K.px, (c.y() - K.v0) * z_ref_um / K.py, z_ref_um;
  return T;
}

std::vector<Eigen::Vector2d> TemplateGrid(int w, int h) {
  std::vector<Eigen::Vector2d> g;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) g.emplace_back((c - 1) * 0.5 * (w - 1), (r - 1) * 0.5 * (h - 1));
  return g;
}

Result<PoseEstimate> EstimatePose(const std::vector<Eigen::Vector3d>& X,
                                  const std::vector<Eigen::Vector2d>& x,
                                  const CameraIntrinsics& K, const PosePrior& prior,
                                  const PoseOptions& options) {
  std::string why;
  if (!K.IsValid(&why)) return InvalidInput(why);
  if (!options.IsValid(&why)) return InvalidInput(why);
  if (X.size() != x.size()) return InvalidInput("object and image point counts differ");
  if (X.size() < 3) return InvalidInput("pose needs at least 3 points");
  for (const auto& p : x)
    if (!p.allFinite()) return InvalidInput("non-finite image point");
  Vector6d info_prior;
  for (int d = 0; d < 6; ++d) {
    const double s = prior.std(d);
    if (!(s > 0)) return InvalidInput("prior std must be > 0 (+inf for none)");
    info_prior(d) = std::isfinite(s) ? 1.0 / (s * s) : 0.0;
  }
  const double w_px = 1.0 / (options.pixel_std_px * options.pixel_std_px);
  Eigen::Isometry3d T = prior.mean.ToIsometry();
  PoseEstimate est;
  Matrix6d H_data = Matrix6d::Zero();
  Matrix6d H = Matrix6d::Identity();
  for (int it = 0; it < options.max_iterations; ++it) {
    ++est.iterations;
    H_data.setZero();
    Vector6d b_data = Vector6d::Zero();
    double sq = 0;
    for (size_t i = 0; i < X.size(); ++i) {
      const Eigen::Vector3d Pc = T * X[i];
      const Eigen::Vector2d e = K.Project(Pc) - x[i];
      sq += e.squaredNorm();
      // d Pc / d xi (body twist): [R, -R [X]x]  (eq. 7.22/7.23 at the object origin).
      Eigen::Matrix<double, 3, 6> dP;
      dP.leftCols<3>() = T.linear();
      dP.rightCols<3>() = -T.linear() * Skew(X[i]);
      Eigen::Matrix<double, 2, 3> dpi;
      if (K.model == ProjectionModel::kParallel) {
        dpi << K.px, 0, 0, 0, K.py, 0;
      } else {
        const double z = Pc.z();
        dpi << K.px / z, 0, -K.px * Pc.x() / (z * z), 0, K.py / z, -K.py * Pc.y() / (z * z);
      }
      const Eigen::Matrix<double, 2, 6> J = dpi * dP;
      H_data.noalias() += w_px * J.transpose() * J;
      b_data.noalias() += w_px * J.transpose() * e;
    }
    est.rms_px = std::sqrt(sq / X.size());
    // Prior residual: deviation from the prior mean, in the same pose
    // coordinates (first order in the rotation).
    const Vector6d dev = Pose6::FromIsometry(T).AsVector() - prior.mean.AsVector();
    H = H_data;
    H.diagonal() += info_prior;
    const Vector6d b = b_data + info_prior.cwiseProduct(dev);
    // Tiny LM damping keeps fully unobservable, prior-free DoFs finite.
    Matrix6d Hd = H;
    Hd.diagonal().array() += 1e-12 * (1.0 + H.diagonal().array());
    const Vector6d delta = -options.gain * Hd.ldlt().solve(b);
    if (!delta.allFinite()) return Failed("pose registration diverged");
    T = T * Exp(delta);
    if (delta.squaredNorm() < options.tolerance) break;
  }
  est.camera_T_object = Pose6::FromIsometry(T);
  double sq = 0;
  for (size_t i = 0; i < X.size(); ++i) sq += (K.Project(T * X[i]) - x[i]).squaredNorm();
  est.rms_px = std::sqrt(sq / X.size());
  Matrix6d Hd = H;
  Hd.diagonal().array() += 1e-12 * (1.0 + H.diagonal().array());
  est.covariance = Hd.inverse();
  for (int d = 0; d < 6; ++d) {
    est.std(d) = std::sqrt(std::max(0.0, est.covariance(d, d)));
    // Observable: the image halves the variance the prior alone would give.
    // Without a prior, "unobservable" is what only the 1e-12 damping holds.
    const double prior_var = info_prior(d) > 0 ? 1.0 / info_prior(d) : 1e10;
    est.observable[d] = est.covariance(d, d) < 0.5 * prior_var;
  }
  return est;
}

Pose6 StagePoseFromObjectMotion(const Eigen::Isometry3d& o_ref, const Eigen::Isometry3d& o_now,
                                const Eigen::Isometry3d& C, const Eigen::Vector3d& pivot,
                                const Pose6& q_ref) {
  const Eigen::Isometry3d M = o_now * o_ref.inverse();
  const Eigen::Isometry3d F = C.inverse() * M * C * StageTransform(q_ref, pivot);
  const Eigen::Matrix3d R = F.linear();
  const Eigen::Vector3d t = F.translation() - pivot + R * pivot;
  Eigen::Isometry3d Q = Eigen::Isometry3d::Identity();
  Q.linear() = R;
  Q.translation() = t;
  return Pose6::FromIsometry(Q);
}

Eigen::Isometry3d ObjectPoseFromStagePose(const Eigen::Isometry3d& o_ref,
                                          const Eigen::Isometry3d& C,
                                          const Eigen::Vector3d& pivot, const Pose6& q_ref,
                                          const Pose6& q) {
  const Eigen::Isometry3d M =
      C * StageTransform(q, pivot) * StageTransform(q_ref, pivot).inverse() * C.inverse();
  return M * o_ref;
}

}  // namespace semvs::tracker
