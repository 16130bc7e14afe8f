#include "semvs/calibration/calibrate.h"

#include <ceres/ceres.h>

#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>

#include "semvs/calibration/init.h"

namespace semvs::calibration {

bool CalibrationOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (min_views < 1) return fail("min_views must be >= 1");
  if (min_points_per_view < 4) return fail("min_points_per_view must be >= 4");
  if (!(loss_scale_px > 0)) return fail("loss_scale_px must be > 0");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(function_tolerance > 0) || !(parameter_tolerance > 0) || !(gradient_tolerance > 0))
    return fail("tolerances must be > 0");
  if (!(perspective_depth_guess_um > 0)) return fail("perspective_depth_guess_um must be > 0");
  if (!(min_view_difference >= 0)) return fail("min_view_difference must be >= 0");
  if (num_threads < 1) return fail("num_threads must be >= 1");
  if (model != ProjectionModel::kParallel && model != ProjectionModel::kPerspective) return fail("model is unknown");
  if (loss != RobustLoss::kNone && loss != RobustLoss::kHuber && loss != RobustLoss::kCauchy)
    return fail("loss is unknown");
  if (!(covariance_min_reciprocal_condition > 0 && covariance_min_reciprocal_condition < 1))
    return fail("covariance_min_reciprocal_condition must be in (0, 1)");
  return true;
}

std::vector<Eigen::Vector2d> ProjectPoints(ProjectionModel model, const Intrinsics& xi,
                                           const Eigen::Vector3d& angle_axis, const Eigen::Vector3d& t_um,
                                           const std::vector<Eigen::Vector3d>& X_w) {
  const auto a = xi.AsArray();
  std::vector<Eigen::Vector2d> out;
  out.reserve(X_w.size());
  for (const auto& X : X_w) {
    double Xc[3];
    ceres::AngleAxisRotatePoint(angle_axis.data(), X.data(), Xc);
    for (int k = 0; k < 3; ++k) Xc[k] += t_um[k];
    double x = 0, y = 0, uv[2] = {NAN, NAN};
    if (Normalize(model, Xc, &x, &y)) DistortAndScale(a.data(), x, y, uv);
    out.emplace_back(uv[0], uv[1]);
  }
  return out;
}

namespace {

// Dihedral symmetries of a chessboard's corner ordering: a view of the same
// pose may list its corners rotated or mirrored (A -> A Q).
std::array<Eigen::Matrix2d, 8> GridSymmetries() {
  std::array<Eigen::Matrix2d, 8> q;
  const Eigen::Matrix2d rot90 = (Eigen::Matrix2d() << 0, -1, 1, 0).finished();
  const Eigen::Matrix2d mirror = (Eigen::Matrix2d() << 1, 0, 0, -1).finished();
  Eigen::Matrix2d r = Eigen::Matrix2d::Identity();
  for (int k = 0; k < 4; ++k) {
    q[k] = r;
    q[k + 4] = r * mirror;
    r = rot90 * r;
  }
  return q;
}

// True when every view's linear map equals the first one's (up to grid
// symmetries) within `tol` relative: such views carry the information of one.
bool AllViewsIdentical(const std::vector<ViewObservation>& views, double tol) {
  const Eigen::Vector2d c((views[0].width - 1) / 2.0, (views[0].height - 1) / 2.0);
  const Eigen::Matrix2d A0 = FitAffine(views[0], c).A;
  const double n0 = A0.norm();
  if (!(n0 > 0)) return true;
  const auto sym = GridSymmetries();
  for (size_t i = 1; i < views.size(); ++i) {
    const Eigen::Matrix2d Ai = FitAffine(views[i], c).A;
    double best = 1e300;
    for (const auto& Q : sym) best = std::min(best, (Ai - A0 * Q).norm() / n0);
    if (best > tol) return false;
  }
  return true;
}

std::vector<int> ConstantIntrinsics(const CalibrationOptions& o) {
  std::vector<int> c;
  if (o.model == ProjectionModel::kParallel) {
    c.push_back(kU0);
    c.push_back(kV0);
  }
  if (!o.distortion.radial) c.push_back(kK1);
  if (!o.distortion.skew) c.push_back(kSkew);
  if (!o.distortion.spiral) {
    c.push_back(kS1);
    c.push_back(kS2);
  }
  return c;
}

double ElapsedMs(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}


// Every view usable, and the set not degenerate for the model.
Status CheckViews(const std::vector<ViewObservation>& views, const CalibrationOptions& options) {
  if (static_cast<int>(views.size()) < options.min_views)
    return InvalidInput("too few views: " + std::to_string(views.size()) + " (need at least " +
                        std::to_string(options.min_views) + ")");
  for (const auto& v : views) {
    if (v.width != views[0].width || v.height != views[0].height)
      return InvalidInput("view " + v.name + ": image size differs from the first view's");
    if (v.width <= 0 || v.height <= 0) return InvalidInput("view " + v.name + ": no image size");
    if (v.object_um.size() != v.image_px.size())
      return InvalidInput("view " + v.name + ": object and image point counts differ");
    if (static_cast<int>(v.image_px.size()) < options.min_points_per_view)
      return InvalidInput("view " + v.name + ": " + std::to_string(v.image_px.size()) + " points (need " +
                          std::to_string(options.min_points_per_view) + ")");
    for (size_t k = 0; k < v.image_px.size(); ++k)
      if (!v.image_px[k].allFinite() || !v.object_um[k].allFinite())
        return InvalidInput("view " + v.name + ": non-finite point");
  }
  if (views.size() > 1 && AllViewsIdentical(views, options.min_view_difference))
    return InvalidInput("all " + std::to_string(views.size()) +
                        " views show the pattern in the same pose: the intrinsics are not observable; "
                        "move the stage (rotations and tilts) between views");
  if (views.size() == 1 && options.model == ProjectionModel::kPerspective)
    return InvalidInput("the perspective model needs several views");
  return Status::Ok();
}

// The solver's parameters, scaled (see ReprojectionResidual): ξ / xi_scale,
// and per view (δ, t / t_scale) with c_R_w = exp(δ)·R0.
struct Parameters {
  std::array<double, kNumIntrinsics> xi_scale{};
  double t_scale = 0;
  std::array<double, kNumIntrinsics> xi{};
  std::vector<std::array<double, 6>> pose;
  std::vector<Eigen::Matrix3d> R0;

  Eigen::Matrix3d Rotation(size_t i) const {
    const Eigen::Vector3d d(pose[i].data());
    const Eigen::Matrix3d dR =
        d.norm() > 0 ? Eigen::AngleAxisd(d.norm(), d.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
    return dR * R0[i];
  }
  Eigen::Vector3d AngleAxis(size_t i) const {
    const Eigen::AngleAxisd aa(Rotation(i));
    return aa.angle() * aa.axis();
  }
  Eigen::Vector3d Translation(size_t i) const { return Eigen::Vector3d(pose[i].data() + 3) * t_scale; }
  Intrinsics UnscaledXi() const {
    std::array<double, kNumIntrinsics> a;
    for (int k = 0; k < kNumIntrinsics; ++k) a[k] = xi[k] * xi_scale[k];
    return Intrinsics::FromArray(a.data());
  }
};

// Parameter scales: p and γ by the initial p, u0, v0 by the image size, k1,
// s1, s2 by 1/r_max² (r_max: the half diagonal of the image in normalized
// units), translations by the initial depth (perspective) or the half field
// of view in µm (parallel). Starts at the linear initialisation.
Parameters InitialParameters(const LinearInit& init, int width, int height, bool parallel) {
  Parameters P;
  const double r_max = 0.5 * std::hypot(width / init.xi.px, height / init.xi.py);
  P.xi_scale[kPx] = init.xi.px;
  P.xi_scale[kPy] = init.xi.py;
  P.xi_scale[kU0] = P.xi_scale[kV0] = std::max(width, height);
  P.xi_scale[kK1] = P.xi_scale[kS1] = P.xi_scale[kS2] = 1.0 / (r_max * r_max);
  P.xi_scale[kSkew] = init.xi.px;
  for (const auto& p : init.poses) P.t_scale = std::max(P.t_scale, parallel ? 0.0 : std::abs(p.t_um.z()));
  if (parallel || !(P.t_scale > 0)) P.t_scale = r_max;
  P.xi = init.xi.AsArray();
  for (int k = 0; k < kNumIntrinsics; ++k) P.xi[k] /= P.xi_scale[k];
  P.pose.resize(init.poses.size());
  P.R0.resize(init.poses.size());
  for (size_t i = 0; i < init.poses.size(); ++i) {
    const Eigen::Vector3d aa = init.poses[i].angle_axis;
    P.R0[i] = aa.norm() > 0 ? Eigen::AngleAxisd(aa.norm(), aa.normalized()).toRotationMatrix()
                            : Eigen::Matrix3d::Identity();
    for (int k = 0; k < 3; ++k) {
      P.pose[i][k] = 0.0;
      P.pose[i][3 + k] = init.poses[i].t_um[k] / P.t_scale;
    }
  }
  return P;
}

// Eq. 2.26: one residual block per corner, shared ξ, one pose per view; the
// intrinsics the model does not estimate are held constant (res->estimated: the others).
void BuildProblem(const std::vector<ViewObservation>& views, const CalibrationOptions& options, Parameters& P,
                  ceres::Problem* problem, CalibrationResult* res) {
  const bool parallel = options.model == ProjectionModel::kParallel;
  for (size_t i = 0; i < views.size(); ++i) {
    for (size_t k = 0; k < views[i].image_px.size(); ++k) {
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, kNumIntrinsics, 6>(
          new ReprojectionResidual(options.model, views[i].object_um[k], views[i].image_px[k], P.xi_scale,
                                   P.t_scale, P.R0[i]));
      ceres::LossFunction* loss = nullptr;
      if (options.loss == RobustLoss::kHuber) loss = new ceres::HuberLoss(options.loss_scale_px);
      if (options.loss == RobustLoss::kCauchy) loss = new ceres::CauchyLoss(options.loss_scale_px);
      problem->AddResidualBlock(cost, loss, P.xi.data(), P.pose[i].data());
    }
    // Parallel: Z_c does not enter eq. 2.11, so t_z is not a parameter.
    if (parallel) problem->SetManifold(P.pose[i].data(), new ceres::SubsetManifold(6, {5}));
  }
  const std::vector<int> constant = ConstantIntrinsics(options);
  if (!constant.empty()) problem->SetManifold(P.xi.data(), new ceres::SubsetManifold(kNumIntrinsics, constant));
  for (int k = 0; k < kNumIntrinsics; ++k)
    if (std::find(constant.begin(), constant.end(), k) == constant.end()) res->estimated.push_back(k);
}

// LM with the poses eliminated (Schur: poses never share a residual), the
// small reduced system solved in ξ.
ceres::Solver::Options SolverOptions(const CalibrationOptions& options, Parameters& P) {
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (auto& pose : P.pose) ordering->AddElementToGroup(pose.data(), 0);
  ordering->AddElementToGroup(P.xi.data(), 1);
  so.linear_solver_ordering.reset(ordering);
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.num_threads = options.num_threads;
  so.logging_type = ceres::SILENT;
  return so;
}

// Residuals per view (without the robust loss: plain pixel errors) and the overall RMS.
Status ViewResiduals(const std::vector<ViewObservation>& views, const CalibrationOptions& options,
                     const Parameters& P, CalibrationResult* res) {
  const bool parallel = options.model == ProjectionModel::kParallel;
  double ss_all = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    ViewResult vr;
    vr.name = views[i].name;
    vr.points = static_cast<int>(views[i].image_px.size());
    const auto proj = ProjectPoints(options.model, res->intrinsics, P.AngleAxis(i), P.Translation(i), views[i].object_um);
    double ss = 0;
    for (size_t k = 0; k < proj.size(); ++k) {
      const double e2 = (proj[k] - views[i].image_px[k]).squaredNorm();
      ss += e2;
      vr.max_px = std::max(vr.max_px, std::sqrt(e2));
    }
    if (!std::isfinite(ss)) return Failed("calibration: view " + vr.name + " projects behind the camera");
    ss_all += ss;
    vr.rms_px = std::sqrt(ss / std::max(vr.points, 1));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = P.Rotation(i);
    T.translation() = P.Translation(i);
    vr.camera_T_pattern = Pose6::FromIsometry(T);
    vr.depth_estimated = !parallel;
    res->views.push_back(vr);
  }
  res->rms_px = std::sqrt(ss_all / std::max(res->points, 1));
  return Status::Ok();
}

std::string ModelNotes(bool parallel, const CalibrationResult& res, const Parameters& P, const std::string& method) {
  std::ostringstream notes;
  if (parallel) {
    notes << "parallel model: the depth of the pattern is unobservable (eq. 2.35) and is not estimated; "
             "u0, v0 are fixed at the image centre. ";
  } else {
    const double Z1 = P.Translation(0).z();
    notes << "perspective model: p_x/Z_1 = " << res.intrinsics.px / Z1 << " px/µm (Z_1 = " << Z1
          << " µm, first view); at high magnification only this ratio is observable (thesis Table 2.2). ";
  }
  notes << method << ".";
  return notes.str();
}

// Perspective: the scale-free correlation of p_x with the first view's depth.
double PxDepthCorrelation(ceres::Covariance& cov, Parameters& P, const Eigen::Matrix<double, kNumIntrinsics,
                          kNumIntrinsics, Eigen::RowMajor>& C, double sigma2) {
  Eigen::Matrix<double, kNumIntrinsics, 6, Eigen::RowMajor> Cxt;
  Eigen::Matrix<double, 6, 6, Eigen::RowMajor> Ctt;
  cov.GetCovarianceBlock(P.xi.data(), P.pose[0].data(), Cxt.data());
  cov.GetCovarianceBlock(P.pose[0].data(), P.pose[0].data(), Ctt.data());
  return Cxt(kPx, 5) * P.xi_scale[kPx] / std::sqrt(C(kPx, kPx) / sigma2 * Ctt(5, 5));
}

// Covariance of the estimated intrinsics (physical units), scaled by the
// residual variance; pseudo-inverse (see below).
void Covariance(ceres::Problem& problem, const ceres::Solver::Summary& summary, const CalibrationOptions& options,
                Parameters& P, CalibrationResult* res) {
  const bool parallel = options.model == ProjectionModel::kParallel;
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  // Pseudo-inverse: an untilted view's out-of-plane rotation is only
  // second-order observable with the parallel model (PHYSICS.md, "tilt"),
  // an exact null direction of the pose block that says nothing about ξ.
  co.null_space_rank = -1;
  co.min_reciprocal_condition_number = options.covariance_min_reciprocal_condition;
  co.num_threads = options.num_threads;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks = {{P.xi.data(), P.xi.data()}};
  if (!parallel) {
    blocks.emplace_back(P.xi.data(), P.pose[0].data());
    blocks.emplace_back(P.pose[0].data(), P.pose[0].data());
  }
  const int dof = problem.NumResiduals() - summary.num_effective_parameters;
  if (dof <= 0) {
    res->covariance_note = "no redundancy: as many parameters as residuals";
    return;
  }
  if (!cov.Compute(blocks, &problem)) {
    res->covariance_note =
        "covariance not computable: the Jacobian is rank deficient (parameters not separable with these views)";
    return;
  }
  const double sigma2 = 2 * summary.final_cost / dof;
  Eigen::Matrix<double, kNumIntrinsics, kNumIntrinsics, Eigen::RowMajor> C;
  cov.GetCovarianceBlock(P.xi.data(), P.xi.data(), C.data());
  // Back to physical units: C_ξ = S C' S with S = diag(xi_scale).
  C = sigma2 * Eigen::Map<const Eigen::Matrix<double, kNumIntrinsics, 1>>(P.xi_scale.data()).asDiagonal() * C *
      Eigen::Map<const Eigen::Matrix<double, kNumIntrinsics, 1>>(P.xi_scale.data()).asDiagonal();
  const int m = static_cast<int>(res->estimated.size());
  res->covariance.resize(m, m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) res->covariance(a, b) = C(res->estimated[a], res->estimated[b]);
  std::array<double, kNumIntrinsics> sd{};
  for (int k : res->estimated) sd[k] = std::sqrt(std::max(0.0, C(k, k)));
  res->stddev = Intrinsics::FromArray(sd.data());
  res->covariance_ok = true;
  res->covariance_note = "residual sigma " + std::to_string(std::sqrt(sigma2)) + " px";
  if (!parallel)
    res->covariance_note += "; correlation(p_x, Z_1) = " + std::to_string(PxDepthCorrelation(cov, P, C, sigma2));
}

}  // namespace

// Check, initialise (closed form), refine (Ceres, eq. 2.26), residuals, covariance.
Result<CalibrationResult> Calibrate(const std::vector<ViewObservation>& views, const CalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("calibration options: " + why);
  if (Status s = CheckViews(views, options); !s.ok()) return s;
  const bool parallel = options.model == ProjectionModel::kParallel;
  auto init = parallel ? InitParallel(views) : InitPerspective(views, options.perspective_depth_guess_um);
  if (!init.ok()) return init.status();

  CalibrationResult res;
  res.model = options.model;
  res.distortion = options.distortion;
  res.width = views[0].width;
  res.height = views[0].height;
  res.initial = init->xi;
  Parameters P = InitialParameters(init.value(), res.width, res.height, parallel);
  ceres::Problem problem;
  BuildProblem(views, options, P, &problem, &res);
  double cost0 = 0;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost0, nullptr, nullptr, nullptr);
  res.points = problem.NumResiduals() / 2;
  res.initial_rms_px = std::sqrt(2 * cost0 / std::max(res.points, 1));

  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(options, P), &problem, &summary);
  res.iterations = static_cast<int>(summary.iterations.size());
  res.termination = summary.BriefReport();
  res.intrinsics = P.UnscaledXi();
  if (!summary.IsSolutionUsable() || !res.intrinsics.AllFinite() || !(res.intrinsics.px > 0) ||
      !(res.intrinsics.py > 0))
    return Failed("calibration did not converge: " + summary.message);
  if (Status s = ViewResiduals(views, options, P, &res); !s.ok()) return s;
  res.depth_observable = !parallel;
  res.notes = ModelNotes(parallel, res, P, init->method);
  if (options.compute_covariance) Covariance(problem, summary, options, P, &res);
  res.solve_ms = ElapsedMs(t0);
  return res;
}

}  // namespace semvs::calibration
