#include "semvs/calibration/hand_eye.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace semvs::calibration {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

Eigen::Matrix3d Exp(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

Status CheckMoves(const std::vector<HandEyeMove>& moves, const HandEyeOptions& o) {
  if (static_cast<int>(moves.size()) < o.min_moves)
    return InvalidInput("hand-eye: " + std::to_string(moves.size()) + " moves, at least " +
                        std::to_string(o.min_moves) + " needed (x, y and z moves of the stage)");
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const auto& m : moves) {
    if (!m.stage_move_um.allFinite() || !m.image_shift_px.allFinite())
      return InvalidInput("hand-eye: move '" + m.name + "' is not finite");
    if (m.stage_move_um.norm() < o.min_move_um)
      return InvalidInput("hand-eye: move '" + m.name + "' is shorter than " + std::to_string(o.min_move_um) +
                          " um: it carries no direction");
    s += m.stage_move_um * m.stage_move_um.transpose();
  }
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(s).eigenvalues();
  if (!(ev(0) >= o.min_move_spread * ev(2)))
    return InvalidInput("hand-eye: degenerate moves: they do not span the stage's x, y and z axes (eigenvalue "
                        "ratio " + std::to_string(ev(0) / ev(2)) + " < " + std::to_string(o.min_move_spread) +
                        "); without z moves the beam's tilt is unobservable");
  return Status::Ok();
}

// Linear initialisation: A = (Σ Δm Δtᵀ)(Σ Δt Δtᵀ)⁻¹, rows → p and c_R_F.
void LinearInit(const std::vector<HandEyeMove>& moves, Eigen::Matrix3d* r, Eigen::Vector2d* p, double* skew) {
  Eigen::Matrix<double, 2, 3> mt = Eigen::Matrix<double, 2, 3>::Zero();
  Eigen::Matrix3d tt = Eigen::Matrix3d::Zero();
  for (const auto& m : moves) {
    mt += m.image_shift_px * m.stage_move_um.transpose();
    tt += m.stage_move_um * m.stage_move_um.transpose();
  }
  const Eigen::Matrix<double, 2, 3> a = mt * tt.inverse();
  const Eigen::Vector3d r1 = a.row(0).transpose(), r2 = a.row(1).transpose();
  *p = Eigen::Vector2d(r1.norm(), r2.norm());
  Eigen::Matrix3d m;
  m.row(0) = r1.normalized().transpose();
  m.row(1) = r2.normalized().transpose();
  m.row(2) = r1.cross(r2).normalized().transpose();
  *r = NearestRotation(m);
  *skew = std::acos(std::clamp(r1.normalized().dot(r2.normalized()), -1.0, 1.0)) - M_PI / 2;
}

struct Fit {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  Eigen::Matrix<double, 5, 5> jtj = Eigen::Matrix<double, 5, 5>::Zero();
  std::vector<double> residual_px;  // per move, Euclidean
  double ssr = 0;
};

Eigen::Vector2d Predict(const Eigen::Matrix3d& r, const Eigen::Vector2d& p, const Eigen::Vector3d& t) {
  const Eigen::Vector3d c = r * t;
  return {p.x() * c.x(), p.y() * c.y()};
}

// Normal equations of (H.1) at (r, p): J rows per move (2×5).
void Linearise(const std::vector<HandEyeMove>& moves, Fit* f, Eigen::Matrix<double, 5, 1>* jtr) {
  f->jtj.setZero();
  jtr->setZero();
  f->ssr = 0;
  f->residual_px.clear();
  for (const auto& m : moves) {
    const Eigen::Vector3d c = f->r * m.stage_move_um;
    Eigen::Matrix<double, 2, 5> j;
    const Eigen::Matrix3d dc = -f->r * Skew(m.stage_move_um);  // ∂(R Exp(δ) t)/∂δ at δ = 0
    j.block<1, 3>(0, 0) = f->p.x() * dc.row(0);
    j.block<1, 3>(1, 0) = f->p.y() * dc.row(1);
    j.block<2, 2>(0, 3) << c.x(), 0, 0, c.y();
    const Eigen::Vector2d e = m.image_shift_px - Predict(f->r, f->p, m.stage_move_um);
    f->jtj += j.transpose() * j;
    *jtr += j.transpose() * e;
    f->ssr += e.squaredNorm();
    f->residual_px.push_back(e.norm());
  }
}

Result<Fit> GaussNewton(const std::vector<HandEyeMove>& moves, Fit f, int iterations) {
  Eigen::Matrix<double, 5, 1> jtr;
  for (int it = 0; it < iterations; ++it) {
    Linearise(moves, &f, &jtr);
    const Eigen::Matrix<double, 5, 1> step = f.jtj.ldlt().solve(jtr);
    if (!step.allFinite()) return Failed("hand-eye: the fit diverged (singular normal equations)");
    f.r = f.r * Exp(step.head<3>());
    f.p += step.tail<2>();
    if (step.head<3>().norm() < 1e-12 && step.tail<2>().norm() < 1e-12 * f.p.norm()) break;
  }
  Linearise(moves, &f, &jtr);
  if (!f.r.allFinite() || !(f.p.minCoeff() > 0)) return Failed("hand-eye: the fit gave no finite rotation");
  return f;
}

// Residual of each move predicted by the fit of the others (0 for a move the
// others cannot replace: without it the moves would not span the axes).
std::vector<double> LeaveOneOutResiduals(const std::vector<HandEyeMove>& moves, const Fit& all,
                                         const HandEyeOptions& o) {
  std::vector<double> out(moves.size(), 0.0);
  for (size_t i = 0; i < moves.size(); ++i) {
    std::vector<HandEyeMove> rest = moves;
    rest.erase(rest.begin() + i);
    HandEyeOptions relaxed = o;
    relaxed.min_moves = 3;
    if (!CheckMoves(rest, relaxed).ok()) continue;
    auto f = GaussNewton(rest, all, o.max_iterations);
    if (!f.ok()) continue;
    out[i] = (moves[i].image_shift_px - Predict(f->r, f->p, moves[i].stage_move_um)).norm();
  }
  return out;
}

}  // namespace

bool HandEyeOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (min_moves < 3) return fail("min_moves must be >= 3 (5 parameters, 2 equations per move)");
  if (!(min_move_spread > 0 && min_move_spread < 1)) return fail("min_move_spread must be in (0, 1)");
  if (!(min_move_um > 0)) return fail("min_move_um must be > 0");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(outlier_floor_px > 0) || !(outlier_sigmas > 0)) return fail("outlier bounds must be > 0");
  return true;
}

Result<HandEyeResult> EstimateHandEye(const std::vector<HandEyeMove>& moves_in, const HandEyeOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidInput("hand-eye options: " + why);
  const Status ok = CheckMoves(moves_in, o);
  if (!ok.ok()) return ok;
  std::vector<HandEyeMove> moves = moves_in;
  HandEyeResult out;
  Fit init;
  LinearInit(moves, &init.r, &init.p, &out.skew_rad);
  auto fit = GaussNewton(moves, init, o.max_iterations);
  if (!fit.ok()) return fit.status();
  // Mis-registered frames must not bend the rotation: drop the move with the
  // worst leave-one-out residual while it is an outlier.
  while (static_cast<int>(moves.size()) > o.min_moves) {
    const std::vector<double> loo = LeaveOneOutResiduals(moves, fit.value(), o);
    const size_t worst = std::max_element(loo.begin(), loo.end()) - loo.begin();
    std::vector<HandEyeMove> rest = moves;
    rest.erase(rest.begin() + worst);
    auto without = GaussNewton(rest, fit.value(), o.max_iterations);
    if (!without.ok()) break;
    // The scale of the others' residuals, with the suspect left out.
    const double scale = std::sqrt(without->ssr / std::max<size_t>(1, 2 * rest.size() - 5));
    const double bound = std::max(o.outlier_floor_px, o.outlier_sigmas * scale);
    if (!(loo[worst] > bound)) break;
    out.rejected.push_back(moves[worst].name + ": residual " + std::to_string(loo[worst]) + " px (left out)");
    moves = std::move(rest);
    fit = std::move(without);
  }
  const int n = static_cast<int>(moves.size());
  out.camera_R_stage = fit->r;
  out.px_per_um = fit->p;
  out.moves_used = n;
  out.rms_px = std::sqrt(fit->ssr / n);
  out.max_px = *std::max_element(fit->residual_px.begin(), fit->residual_px.end());
  const double sigma2 = fit->ssr / std::max(1, 2 * n - 5);
  out.covariance = sigma2 * fit->jtj.inverse();
  if (!out.covariance.allFinite()) return Failed("hand-eye: the covariance is not finite");
  return out;
}

Eigen::Vector3d HandEyeResult::RotationSigmaDeg() const {
  return covariance.diagonal().head<3>().cwiseMax(0).cwiseSqrt() * kRadToDeg;
}

Eigen::Vector2d HandEyeResult::PxPerUmSigma() const { return covariance.diagonal().tail<2>().cwiseMax(0).cwiseSqrt(); }

Eigen::Isometry3d HandEyeResult::CameraTStage(const Eigen::Isometry3d& nominal) const {
  Eigen::Isometry3d t = nominal;
  t.linear() = camera_R_stage;
  return t;
}

std::vector<Eigen::Vector3d> HandEyeMoveSet(double xy_um, double z_um) {
  std::vector<Eigen::Vector3d> m;
  for (double s : {1.0, -1.0}) {
    m.emplace_back(s * xy_um, 0, 0);
    m.emplace_back(0, s * xy_um, 0);
    m.emplace_back(s * xy_um, s * xy_um, 0);
    m.emplace_back(s * xy_um, -s * xy_um, 0);
    m.emplace_back(0, 0, s * z_um);
  }
  return m;
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * kRadToDeg;
}

Pose6 RotationErrorVsNominal(const Eigen::Matrix3d& nominal, const Eigen::Matrix3d& estimate) {
  Eigen::Isometry3d e = Eigen::Isometry3d::Identity();
  e.linear() = nominal.transpose() * estimate;
  Pose6 p = Pose6::FromIsometry(e);
  p.x_um = p.y_um = p.z_um = 0;
  return p;
}

}  // namespace semvs::calibration
