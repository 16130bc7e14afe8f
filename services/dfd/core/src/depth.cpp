#include "semvs/dfd/depth.h"

#include "internal.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

namespace semvs::dfd {
namespace {

bool OnSide(double z, double focus, DefocusSide side) {
  return side == DefocusSide::kBelowFocus ? z <= focus : z >= focus;
}

// Picks the root inside [lo, hi]; if none, returns the nearest edge as clamped.
DepthEstimate PickRoot(const std::vector<double>& roots, double lo, double hi, double focus,
                       double fallback) {
  DepthEstimate e;
  for (double z : roots) {
    if (z >= lo - 1e-9 && z <= hi + 1e-9) {
      e.z_um = std::clamp(z, lo, hi);
      e.defocus_um = e.z_um - focus;
      return e;
    }
  }
  e.z_um = fallback;
  e.defocus_um = fallback - focus;
  e.clamped = true;
  return e;
}

}  // namespace

std::string_view ToString(DefocusSide side) {
  return side == DefocusSide::kBelowFocus ? "below_focus" : "above_focus";
}

bool DepthTrainingOptions::IsValid(std::string* why) const {
  if (!(sigma_exclusion_um >= 0)) {
    if (why) *why = "sigma_exclusion_um must be >= 0";
    return false;
  }
  if (!(tikhonov_lambda >= 0)) {
    if (why) *why = "tikhonov_lambda must be >= 0";
    return false;
  }
  if (min_samples < 6) {
    if (why) *why = "min_samples must be >= 6 (eq. 7.27 has 5 coefficients)";
    return false;
  }
  return true;
}

double DepthModel::PredictG(double z_um) const {
  return g_model.Evaluate(std::clamp(z_um, z_min_um, z_max_um));
}

double DepthModel::PredictSigma(double z_um) const {
  const double z = std::clamp(z_um, z_min_um, z_max_um);
  if (sigma_sq_quadratic) {
    const auto& q = *sigma_sq_quadratic;
    const double zn = (z - q[0]) / q[1];
    return std::sqrt(std::max(0.0, q[2] + q[3] * zn + q[4] * zn * zn));
  }
  if (sigma_model) return sigma_model->Evaluate(z);
  return std::numeric_limits<double>::quiet_NaN();
}

Result<DepthModel> TrainDepthModel(const std::vector<TrainingSample>& samples,
                                   const DepthTrainingOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("depth training options: " + why);
  if (samples.size() < 3) return InvalidInput("depth training: fewer than 3 samples");
  std::vector<TrainingSample> s = samples;
  for (const auto& t : s) {
    if (!std::isfinite(t.z_um) || !std::isfinite(t.g) || (t.sigma_valid && !std::isfinite(t.sigma_px)))
      return InvalidInput("depth training: non-finite sample");
  }
  std::sort(s.begin(), s.end(), [](const auto& a, const auto& b) { return a.z_um < b.z_um; });
  // Best focus: argmax G, refined by the parabola through it and its neighbours.
  size_t best = 0;
  for (size_t i = 1; i < s.size(); ++i) {
    if (s[i].g > s[best].g) best = i;
  }
  double focus = s[best].z_um;
  if (best > 0 && best + 1 < s.size()) {
    const double z0 = s[best - 1].z_um, z1 = s[best].z_um, z2 = s[best + 1].z_um;
    const double g0 = s[best - 1].g, g1 = s[best].g, g2 = s[best + 1].g;
    const double den = (z0 - z1) * (z0 - z2) * (z1 - z2);
    const double a = (z2 * (g1 - g0) + z1 * (g0 - g2) + z0 * (g2 - g1)) / den;
    const double b = (z2 * z2 * (g0 - g1) + z1 * z1 * (g2 - g0) + z0 * z0 * (g1 - g2)) / den;
    if (a < 0) focus = std::clamp(-b / (2 * a), z0, z2);
  }
  DepthModel model;
  model.best_focus_z_um = focus;
  model.side = options.side;
  std::vector<double> zg, gg, zs, ss;
  for (const auto& t : s) {
    if (!OnSide(t.z_um, focus, options.side) && std::abs(t.z_um - focus) > 1e-9) continue;
    zg.push_back(t.z_um);
    gg.push_back(t.g);
    if (t.sigma_valid && t.sigma_px > 1e-3 &&
        std::abs(t.z_um - focus) >= options.sigma_exclusion_um) {
      zs.push_back(t.z_um);
      ss.push_back(t.sigma_px);
    }
  }
  // Include the sample at the focus from the other side too (the peak anchors the fit).
  if (static_cast<int>(zg.size()) < options.min_samples) {
    return Refused("depth training: " + std::to_string(zg.size()) + " samples on the " +
                   std::string(ToString(options.side)) + " side, need " +
                   std::to_string(options.min_samples));
  }
  model.z_min_um = options.side == DefocusSide::kBelowFocus ? zg.front() : focus;
  model.z_max_um = options.side == DefocusSide::kBelowFocus ? focus : zg.back();
  RationalFitOptions fo;
  fo.form = RationalForm::kQuadraticOverQuadratic;
  fo.tikhonov_lambda = options.tikhonov_lambda;
  auto gm = FitRational(zg, gg, fo);
  if (!gm.ok()) return Refused("depth training: G model: " + gm.status().message());
  model.g_model = *gm;
  model.g_residual_std = gm->rms_residual;
  model.sigma_form = options.sigma_form;
  if (zs.size() >= 4 && options.sigma_form == SigmaForm::kQuadraticSigmaSq) {
    // Linear least squares of σ² on (1, z', z'²).
    double lo = zs.front(), hi = zs.front();
    for (double z : zs) lo = std::min(lo, z), hi = std::max(hi, z);
    const double center = 0.5 * (lo + hi), scale = std::max(0.5 * (hi - lo), 1e-9);
    Eigen::MatrixXd a(zs.size(), 3);
    Eigen::VectorXd b(zs.size());
    for (size_t i = 0; i < zs.size(); ++i) {
      const double z = (zs[i] - center) / scale;
      a.row(i) << 1.0, z, z * z;
      b[i] = ss[i] * ss[i];
    }
    Eigen::Matrix3d ata = a.transpose() * a;
    ata.diagonal().array() += options.tikhonov_lambda;
    const Eigen::Vector3d c = ata.ldlt().solve(a.transpose() * b);
    if (c.allFinite()) {
      model.sigma_sq_quadratic = std::array<double, 5>{center, scale, c[0], c[1], c[2]};
      double se = 0;
      for (size_t i = 0; i < zs.size(); ++i) se += std::pow(model.PredictSigma(zs[i]) - ss[i], 2);
      model.sigma_residual_std = std::sqrt(se / zs.size());
    }
  } else if (zs.size() >= 4) {
    RationalFitOptions so;
    so.form = RationalForm::kInverseQuadratic;
    so.tikhonov_lambda = options.tikhonov_lambda;
    auto sm = FitRational(zs, ss, so);
    if (sm.ok()) {
      model.sigma_model = *sm;
      model.sigma_residual_std = sm->rms_residual;
    }
  }
  return model;
}

Result<DepthEstimate> DepthFromSigma(const DepthModel& model, double sigma_px) {
  if (!model.has_sigma_model()) return Refused("depth from σ: the model has no σ(Z) fit (no reference during training?)");
  if (!std::isfinite(sigma_px)) return InvalidInput("depth from σ: non-finite σ");
  const bool below = model.side == DefocusSide::kBelowFocus;
  const double far = below ? model.z_min_um : model.z_max_um;
  if (sigma_px <= 0) {
    DepthEstimate e{model.best_focus_z_um, 0.0, true};
    return e;
  }
  // Fallback when no root lies in range: the edge whose σ is nearer.
  const double s_far = model.PredictSigma(far);
  const double fallback = sigma_px >= s_far ? far : model.best_focus_z_um;
  std::vector<double> roots;
  if (model.sigma_sq_quadratic) {
    const auto& q = *model.sigma_sq_quadratic;
    roots = internal::SolveQuadratic(q[4], q[3], q[2] - sigma_px * sigma_px);
    for (double& z : roots) z = q[0] + z * q[1];
  } else {
    roots = model.sigma_model->Solve(sigma_px);
  }
  // σ falls towards the focus: keep roots with the slope expected on this side.
  std::vector<double> good;
  for (double z : roots) {
    const double h = 1e-3;
    const double d = model.PredictSigma(z + h) - model.PredictSigma(z - h);
    if ((below && d <= 0) || (!below && d >= 0)) good.push_back(z);
  }
  if (good.empty()) good = roots;
  return PickRoot(good, model.z_min_um, model.z_max_um, model.best_focus_z_um, fallback);
}

Result<DepthEstimate> DepthFromGradient(const DepthModel& model, double g) {
  if (!std::isfinite(g)) return InvalidInput("depth from G: non-finite G");
  const bool below = model.side == DefocusSide::kBelowFocus;
  const double far = below ? model.z_min_um : model.z_max_um;
  const double g_far = model.g_model.Evaluate(far);
  const double fallback = g <= g_far ? far : model.best_focus_z_um;
  // Several roots may lie in range when the fit is not monotonic: take the
  // one whose slope has the sign expected on this side (G rises towards focus).
  std::vector<double> roots = model.g_model.Solve(g);
  std::vector<double> good;
  for (double z : roots) {
    const double d = model.g_model.Derivative(z);
    if ((below && d >= 0) || (!below && d <= 0)) good.push_back(z);
  }
  if (good.empty()) good = roots;
  return PickRoot(good, model.z_min_um, model.z_max_um, model.best_focus_z_um, fallback);
}

}  // namespace semvs::dfd
