#include "semvs/calibration/init.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace semvs::calibration {
namespace {

Eigen::Vector2d Centre(const ViewObservation& v) { return {(v.width - 1) / 2.0, (v.height - 1) / 2.0}; }

// Nearest rotation (Frobenius) to M.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1;
    R = U * svd.matrixV().transpose();
  }
  return R;
}

Eigen::Vector3d ToAngleAxis(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace

AffineFit FitAffine(const ViewObservation& view, const Eigen::Vector2d& centre_px) {
  const int n = static_cast<int>(view.image_px.size());
  Eigen::MatrixXd M(n, 3);
  Eigen::MatrixXd rhs(n, 2);
  for (int i = 0; i < n; ++i) {
    M.row(i) << view.object_um[i].x(), view.object_um[i].y(), 1.0;
    rhs.row(i) = (view.image_px[i] - centre_px).transpose();
  }
  const Eigen::MatrixXd sol = M.colPivHouseholderQr().solve(rhs);  // 3x2
  AffineFit fit;
  fit.A = sol.topRows(2).transpose();
  fit.b = sol.row(2).transpose();
  fit.rms_px = std::sqrt((M * sol - rhs).squaredNorm() / std::max(n, 1));
  return fit;
}

Result<LinearInit> InitParallel(const std::vector<ViewObservation>& views) {
  if (views.empty()) return InvalidInput("no views");
  std::vector<AffineFit> fits;
  for (const auto& v : views) fits.push_back(FitAffine(v, Centre(v)));

  // |a1|² q_x + |a2|² q_y − det(A)² w = 1 for every view.
  const int n = static_cast<int>(fits.size());
  Eigen::MatrixXd L(n, 3);
  Eigen::VectorXd ones = Eigen::VectorXd::Ones(n);
  double max_a1 = 0, max_a2 = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a1 = fits[i].A.row(0), a2 = fits[i].A.row(1);
    L.row(i) << a1.squaredNorm(), a2.squaredNorm(), -std::pow(fits[i].A.determinant(), 2);
    max_a1 = std::max(max_a1, a1.norm());
    max_a2 = std::max(max_a2, a2.norm());
  }
  if (!(max_a1 > 0 && max_a2 > 0)) return Failed("parallel init: degenerate affine fits");
  // Column scaling keeps the 3x3 system conditioned (p² spans 1 .. 1e4).
  Eigen::Vector3d scale(1.0 / (max_a1 * max_a1), 1.0 / (max_a2 * max_a2), 1.0 / std::pow(max_a1 * max_a2, 2));
  double px = max_a1, py = max_a2;
  LinearInit init;
  init.method = "parallel: p = max row norm of the affine maps (views lack tilt diversity for the factorisation)";
  if (n >= 3) {
    const Eigen::MatrixXd Ls = L * scale.asDiagonal().inverse();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(Ls, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Eigen::Vector3d s = svd.singularValues();
    if (s(2) > 1e-6 * s(0)) {
      const Eigen::Vector3d qs = svd.solve(ones);
      const double qx = qs(0) / scale(0), qy = qs(1) / scale(1);
      // Accept only a physically consistent solution: q > 0 and every view's
      // row norm below the pixel size (|m_i| <= 1, within noise).
      if (qx > 0 && qy > 0 && 1.0 / std::sqrt(qx) > 0.98 * max_a1 && 1.0 / std::sqrt(qy) > 0.98 * max_a2) {
        px = std::max(1.0 / std::sqrt(qx), max_a1);
        py = std::max(1.0 / std::sqrt(qy), max_a2);
        init.method = "parallel: orthographic factorisation";
      }
    }
  }
  init.xi.px = px;
  init.xi.py = py;
  init.xi.u0 = (views[0].width - 1) / 2.0;
  init.xi.v0 = (views[0].height - 1) / 2.0;
  for (const auto& f : fits) {
    const Eigen::Vector2d m1 = f.A.row(0).transpose() / px;
    const Eigen::Vector2d m2 = f.A.row(1).transpose() / py;
    // Out-of-plane components from the row norms; r1 · r2 = 0 gives only the
    // relative sign (r13 r23 = −m1 · m2). Dividing by a small r13 instead
    // would blow up the noise of nearly untilted views.
    const double r13 = std::sqrt(std::max(0.0, 1.0 - m1.squaredNorm()));
    double r23 = std::sqrt(std::max(0.0, 1.0 - m2.squaredNorm()));
    if (m1.dot(m2) > 0) r23 = -r23;
    Eigen::Vector3d r1(m1.x(), m1.y(), r13), r2(m2.x(), m2.y(), r23);
    Eigen::Matrix3d R;
    R.row(0) = r1.normalized();
    R.row(1) = r2.normalized();
    R.row(2) = r1.cross(r2).normalized();
    ViewPoseInit pose;
    pose.angle_axis = ToAngleAxis(NearestRotation(R));
    pose.t_um = Eigen::Vector3d(f.b.x() / px, f.b.y() / py, 0.0);
    init.poses.push_back(pose);
  }
  return init;
}

Result<LinearInit> InitPerspective(const std::vector<ViewObservation>& views, double depth_guess_um) {
  if (views.empty()) return InvalidInput("no views");
  const double cx = (views[0].width - 1) / 2.0, cy = (views[0].height - 1) / 2.0;
  std::vector<Eigen::Matrix3d> Hs;
  double perspective_strength = 0;  // max |h3·X| / h33: how far from affine the views are
  Eigen::MatrixXd L(2 * views.size(), 2);
  Eigen::VectorXd rhs(2 * views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    std::vector<cv::Point2d> plane, img;
    for (size_t k = 0; k < views[i].image_px.size(); ++k) {
      plane.emplace_back(views[i].object_um[k].x(), views[i].object_um[k].y());
      img.emplace_back(views[i].image_px[k].x() - cx, views[i].image_px[k].y() - cy);
    }
    const cv::Mat Hcv = cv::findHomography(plane, img, 0);
    if (Hcv.empty()) return Failed("perspective init: no homography for view " + views[i].name);
    Eigen::Matrix3d H;
    cv::cv2eigen(Hcv, H);
    H /= H(2, 2);
    for (const auto& p : plane)
      perspective_strength = std::max(perspective_strength, std::abs(H(2, 0) * p.x + H(2, 1) * p.y));
    Hs.push_back(H);
    // B = diag(a, b, 1) = K^-T K^-1 with K = diag(f_x, f_y, 1):
    //   h1ᵀ B h2 = 0,  h1ᵀ B h1 − h2ᵀ B h2 = 0.
    const Eigen::Vector3d h1 = H.col(0), h2 = H.col(1);
    L.row(2 * i) << h1(0) * h2(0), h1(1) * h2(1);
    rhs(2 * i) = -h1(2) * h2(2);
    L.row(2 * i + 1) << h1(0) * h1(0) - h2(0) * h2(0), h1(1) * h1(1) - h2(1) * h2(1);
    rhs(2 * i + 1) = -(h1(2) * h1(2) - h2(2) * h2(2));
  }
  LinearInit init;
  double fx = 0, fy = 0;
  bool zhang_ok = false;
  if (perspective_strength > 2e-3) {
    // Column scaling: a, b ~ 1/f² span many decades.
    const double s0 = L.col(0).norm(), s1 = L.col(1).norm();
    if (s0 > 0 && s1 > 0) {
      Eigen::MatrixXd Ls = L;
      Ls.col(0) /= s0;
      Ls.col(1) /= s1;
      const Eigen::Vector2d ab = Ls.colPivHouseholderQr().solve(rhs);
      const double a = ab(0) / s0, b = ab(1) / s1;
      if (a > 0 && b > 0) {
        fx = 1.0 / std::sqrt(a);
        fy = 1.0 / std::sqrt(b);
        zhang_ok = std::isfinite(fx) && std::isfinite(fy);
      }
    }
  }
  if (!zhang_ok) {
    auto par = InitParallel(views);
    if (!par.ok()) return par.status();
    init = par.value();
    init.xi.px *= depth_guess_um;  // f = p·Z
    init.xi.py *= depth_guess_um;
    for (auto& p : init.poses) {
      p.t_um.z() = depth_guess_um;
      // The parallel init placed the pattern origin at X_c = b/p; keep its
      // image position at depth Z (x = X/Z, u − u0 = f x).
    }
    init.method = "perspective: views nearly affine (strength " + std::to_string(perspective_strength) +
                  "), f = p·Z with Z guessed at " + std::to_string(depth_guess_um) +
                  " µm; p and Z are not separable here, only p/Z";
    return init;
  }
  init.method = "perspective: Zhang homographies, principal point at the image centre";
  init.xi.px = fx;
  init.xi.py = fy;
  init.xi.u0 = cx;
  init.xi.v0 = cy;
  const Eigen::Matrix3d Kinv = Eigen::Vector3d(1.0 / fx, 1.0 / fy, 1.0).asDiagonal();
  for (const auto& H : Hs) {
    Eigen::Matrix3d M = Kinv * H;
    double lambda = 2.0 / (M.col(0).norm() + M.col(1).norm());
    if (M(2, 2) * lambda < 0) lambda = -lambda;  // pattern in front of the camera
    const Eigen::Vector3d r1 = lambda * M.col(0), r2 = lambda * M.col(1);
    Eigen::Matrix3d R;
    R << r1, r2, r1.cross(r2);
    ViewPoseInit pose;
    pose.angle_axis = ToAngleAxis(NearestRotation(R));
    pose.t_um = lambda * M.col(2);
    init.poses.push_back(pose);
  }
  return init;
}

}  // namespace semvs::calibration
