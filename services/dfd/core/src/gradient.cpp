#include "semvs/dfd/gradient.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Dense>

#include "internal.h"
#include "semvs/common/noise_level.h"

namespace semvs::dfd {
namespace internal {

std::vector<double> SolveQuadratic(double a, double b, double c) {
  std::vector<double> roots;
  const double scale = std::max({std::abs(a), std::abs(b), std::abs(c)});
  if (scale == 0) return roots;
  if (std::abs(a) <= 1e-12 * scale) {
    if (std::abs(b) > 1e-12 * scale) roots.push_back(-c / b);
    return roots;
  }
  const double disc = b * b - 4 * a * c;
  if (disc < 0) return roots;
  // Numerically stable form.
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  const double r1 = q / a;
  const double r2 = q != 0 ? c / q : r1;
  roots = {std::min(r1, r2), std::max(r1, r2)};
  if (disc == 0) roots.pop_back();
  return roots;
}

}  // namespace internal

namespace {
using internal::SolveQuadratic;

// Accumulators of the fused pass over one ROI.
struct FusedSums {
  double g = 0;       // Σ gx² + gy²
  double dg = 0;      // Σ gx·(Sx L) + gy·(Sy L), L = ∇²I  → ∂G/∂(σ²)
};

// One pass over the interior rows: Sobel gradients of I and of its Laplacian L.
FusedSums FusedPass(const cv::Mat& f, const cv::Mat& lap) {
  FusedSums s;
  const int w = f.cols;
  for (int y = 1; y + 1 < f.rows; ++y) {
    const float* a = f.ptr<float>(y - 1);
    const float* b = f.ptr<float>(y);
    const float* c = f.ptr<float>(y + 1);
    const float* la = lap.ptr<float>(y - 1);
    const float* lb = lap.ptr<float>(y);
    const float* lc = lap.ptr<float>(y + 1);
    float acc_g = 0, acc_d = 0;
    for (int x = 1; x + 1 < w; ++x) {
      const float gx = (a[x + 1] - a[x - 1]) + 2.f * (b[x + 1] - b[x - 1]) + (c[x + 1] - c[x - 1]);
      const float gy = (a[x - 1] + 2.f * a[x] + a[x + 1]) - (c[x - 1] + 2.f * c[x] + c[x + 1]);
      const float lx = (la[x + 1] - la[x - 1]) + 2.f * (lb[x + 1] - lb[x - 1]) + (lc[x + 1] - lc[x - 1]);
      const float ly = (la[x - 1] + 2.f * la[x] + la[x + 1]) - (lc[x - 1] + 2.f * lc[x] + lc[x + 1]);
      acc_g += gx * gx + gy * gy;
      acc_d += gx * lx + gy * ly;
    }
    s.g += acc_g;
    s.dg += acc_d;
  }
  return s;
}

// 5-point Laplacian with replicated borders.
void Laplacian5(const cv::Mat& f, cv::Mat* lap) {
  lap->create(f.size(), CV_32F);
  const int w = f.cols, h = f.rows;
  for (int y = 0; y < h; ++y) {
    const float* up = f.ptr<float>(std::max(0, y - 1));
    const float* mid = f.ptr<float>(y);
    const float* dn = f.ptr<float>(std::min(h - 1, y + 1));
    float* out = lap->ptr<float>(y);
    for (int x = 1; x + 1 < w; ++x) out[x] = mid[x - 1] + mid[x + 1] + up[x] + dn[x] - 4.f * mid[x];
    out[0] = mid[0] + mid[std::min(1, w - 1)] + up[0] + dn[0] - 4.f * mid[0];
    if (w > 1) out[w - 1] = mid[w - 2] + mid[w - 1] + up[w - 1] + dn[w - 1] - 4.f * mid[w - 1];
  }
}

}  // namespace

bool GradientOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(min_contrast_std >= 0)) return fail("min_contrast_std must be >= 0");
  if (!(min_texture_ratio >= 0)) return fail("min_texture_ratio must be >= 0");
  if (!(max_saturated_fraction > 0 && max_saturated_fraction <= 1))
    return fail("max_saturated_fraction must be in (0, 1]");
  if (!std::isfinite(noise_level)) return fail("noise_level must be finite");
  return prefilter.IsValid(why);
}

Result<GradientFeature> ComputeGradientFeature(const cv::Mat& image, const cv::Rect& roi,
                                               const GradientOptions& options,
                                               GradientWorkspace* workspace) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("gradient options: " + why);
  auto r = internal::CheckImageAndRoi(image, roi, 5);
  if (!r.ok()) return r.status();
  GradientWorkspace local;
  GradientWorkspace& ws = workspace ? *workspace : local;
  if (options.prefilter.filter == PreFilter::kNone) {
    image(*r).convertTo(ws.f32_, CV_32F);
  } else {
    auto f = PrefilterRoi(image, *r, options.prefilter);
    if (!f.ok()) return f.status();
    ws.f32_ = *f;
  }
  const cv::Mat& f = ws.f32_;
  Laplacian5(f, &ws.lap_);
  const FusedSums s = FusedPass(f, ws.lap_);

  GradientFeature out;
  out.roi = *r;
  out.pixel_count = (f.cols - 2) * (f.rows - 2);
  out.g = s.g;
  out.g_per_pixel = s.g / out.pixel_count;
  // ∂I/∂(σ²) = ½∇²I, so ∂G/∂(σ²) = Σ 2 ∇I·∇(½∇²I) = Σ ∇I·∇(∇²I).
  out.dg_dsigma_sq_px2 = s.dg;
  // The raw ROI when not pre-filtered (its saturated pixels are then known).
  out.noise_level = options.noise_level >= 0
                        ? options.noise_level
                        : RobustNoiseSigma(options.prefilter.filter == PreFilter::kNone ? image(*r) : f);
  const double noise_g = 24.0 * out.noise_level * out.noise_level;
  out.texture_ratio = noise_g > 0 ? out.g_per_pixel / noise_g
                                  : (out.g_per_pixel > 0 ? std::numeric_limits<double>::infinity() : 0.0);

  if (options.refuse_textureless) {
    // Contrast and saturation in one single-threaded pass (no thread-pool latency).
    double sum = 0, sum2 = 0;
    for (int y = 0; y < f.rows; ++y) {
      const float* row = f.ptr<float>(y);
      double a = 0, a2 = 0;
      for (int x = 0; x < f.cols; ++x) {
        a += row[x];
        a2 += static_cast<double>(row[x]) * row[x];
      }
      sum += a;
      sum2 += a2;
    }
    const double n = static_cast<double>(f.total());
    const double stddev = std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
    if (stddev < options.min_contrast_std) {
      std::ostringstream oss;
      oss << "no focus information: ROI contrast (std " << stddev << " grey levels) is below "
          << options.min_contrast_std;
      return Refused(oss.str());
    }
    if (image.depth() == CV_8U || image.depth() == CV_16U) {
      const cv::Mat src = image(*r);
      const bool is8 = image.depth() == CV_8U;
      const int hi = is8 ? 255 : 65535;
      long count = 0;
      for (int y = 0; y < src.rows; ++y) {
        if (is8) {
          const uint8_t* row = src.ptr<uint8_t>(y);
          for (int x = 0; x < src.cols; ++x) count += (row[x] == 0) | (row[x] == hi);
        } else {
          const uint16_t* row = src.ptr<uint16_t>(y);
          for (int x = 0; x < src.cols; ++x) count += (row[x] == 0) | (row[x] == hi);
        }
      }
      const double saturated = static_cast<double>(count) / static_cast<double>(src.total());
      if (saturated > options.max_saturated_fraction) {
        std::ostringstream oss;
        oss << "no focus information: " << 100.0 * saturated << "% of the ROI is saturated";
        return Refused(oss.str());
      }
    }
    if (out.texture_ratio < options.min_texture_ratio) {
      std::ostringstream oss;
      oss << "no focus information: gradient is at the noise level (G/px " << out.g_per_pixel
          << ", noise σ " << out.noise_level << ", ratio " << out.texture_ratio << " < "
          << options.min_texture_ratio << ")";
      return Refused(oss.str());
    }
  }
  return out;
}

bool BlurModel::IsValid(std::string* why) const {
  if (!(slope_px_per_um > 0) || !std::isfinite(slope_px_per_um)) {
    if (why) *why = "slope_px_per_um must be > 0";
    return false;
  }
  if (!(sigma0_px >= 0) || !std::isfinite(sigma0_px) || !std::isfinite(focus_z_um)) {
    if (why) *why = "sigma0_px must be >= 0 and focus_z_um finite";
    return false;
  }
  return true;
}

double BlurModel::SigmaPx(double z_um) const {
  const double d = slope_px_per_um * (z_um - focus_z_um);
  return std::sqrt(sigma0_px * sigma0_px + d * d);
}

double BlurModel::DsigmaSqDz(double z_um) const {
  return 2.0 * slope_px_per_um * slope_px_per_um * (z_um - focus_z_um);
}

BlurModel BlurModel::FromOptics(double aperture_radius_um, double working_distance_mm,
                                double pixels_per_um, double probe_sigma_um, double focus_z_um) {
  SEMVS_THROW_UNLESS(aperture_radius_um > 0 && working_distance_mm > 0 && pixels_per_um > 0 &&
                         probe_sigma_um >= 0,
                     "BlurModel::FromOptics: aperture, working distance and pixel scale must be > 0");
  const double alpha = aperture_radius_um / (working_distance_mm * 1000.0);
  BlurModel m;
  m.focus_z_um = focus_z_um;
  m.sigma0_px = probe_sigma_um * pixels_per_um;
  m.slope_px_per_um = 0.5 * alpha * pixels_per_um;
  return m;
}

bool RationalFitOptions::IsValid(std::string* why) const {
  if (!(tikhonov_lambda >= 0) || !std::isfinite(tikhonov_lambda)) {
    if (why) *why = "tikhonov_lambda must be >= 0";
    return false;
  }
  if (min_samples < 0) {
    if (why) *why = "min_samples must be >= 0";
    return false;
  }
  return true;
}

double RationalModel::Evaluate(double z_um) const {
  const double z = (z_um - z_center_um) / z_scale_um;
  if (form == RationalForm::kQuadraticOverQuadratic) {
    const double num = coeffs[2] + coeffs[1] * z + coeffs[0] * z * z;
    const double den = coeffs[4] + coeffs[3] * z + z * z;
    return y_scale * num / den;
  }
  return y_scale / (coeffs[2] + coeffs[1] * z + coeffs[0] * z * z);
}

double RationalModel::Derivative(double z_um) const {
  const double z = (z_um - z_center_um) / z_scale_um;
  double d = 0;
  if (form == RationalForm::kQuadraticOverQuadratic) {
    // eq. 4.34
    const double p2 = coeffs[0], p1 = coeffs[1], p0 = coeffs[2], q1 = coeffs[3], q0 = coeffs[4];
    const double den = q0 + q1 * z + z * z;
    d = -((p1 - p2 * q1) * z * z + 2 * (p0 - p2 * q0) * z - p1 * q0 + p0 * q1) / (den * den);
  } else {
    // eq. 4.42
    const double q2 = coeffs[0], q1 = coeffs[1], q0 = coeffs[2];
    const double den = q0 + q1 * z + q2 * z * z;
    d = -(2 * q2 * z + q1) / (den * den);
  }
  return y_scale * d / z_scale_um;
}

std::vector<double> RationalModel::Solve(double y) const {
  const double yn = y / y_scale;
  std::vector<double> roots;
  if (form == RationalForm::kQuadraticOverQuadratic) {
    roots = SolveQuadratic(coeffs[0] - yn, coeffs[1] - yn * coeffs[3], coeffs[2] - yn * coeffs[4]);
  } else {
    if (yn == 0) return {};
    roots = SolveQuadratic(coeffs[0], coeffs[1], coeffs[2] - 1.0 / yn);
  }
  for (double& z : roots) z = z_center_um + z * z_scale_um;
  return roots;
}

std::vector<double> RationalModel::Serialize() const {
  std::vector<double> flat = {form == RationalForm::kQuadraticOverQuadratic ? 5.0 : 3.0,
                              z_center_um, z_scale_um, y_scale};
  flat.insert(flat.end(), coeffs.begin(), coeffs.end());
  return flat;
}

Result<RationalModel> RationalModel::Deserialize(std::span<const double> flat) {
  if (flat.size() < 4) return InvalidInput("rational model: too short");
  RationalModel m;
  if (flat[0] == 5.0) {
    m.form = RationalForm::kQuadraticOverQuadratic;
  } else if (flat[0] == 3.0) {
    m.form = RationalForm::kInverseQuadratic;
  } else {
    return InvalidInput("rational model: unknown form tag");
  }
  const size_t n = static_cast<size_t>(flat[0]);
  if (flat.size() != 4 + n) return InvalidInput("rational model: wrong coefficient count");
  m.z_center_um = flat[1];
  m.z_scale_um = flat[2];
  m.y_scale = flat[3];
  if (!(m.z_scale_um > 0) || !(m.y_scale != 0)) return InvalidInput("rational model: bad scales");
  m.coeffs.assign(flat.begin() + 4, flat.end());
  return m;
}

Result<RationalModel> FitRational(std::span<const double> z_um, std::span<const double> y,
                                  const RationalFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("rational fit options: " + why);
  if (z_um.size() != y.size()) return InvalidInput("rational fit: z and y sizes differ");
  const bool five = options.form == RationalForm::kQuadraticOverQuadratic;
  const int k = five ? 5 : 3;
  const int need = options.min_samples > 0 ? options.min_samples : k + 1;
  const int n = static_cast<int>(z_um.size());
  if (n < need) {
    return InvalidInput("rational fit: " + std::to_string(n) + " samples, need " +
                        std::to_string(need));
  }
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin, ymax = 0, zsum = 0;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(z_um[i]) || !std::isfinite(y[i])) return InvalidInput("rational fit: non-finite sample");
    if (!five && !(y[i] > 0)) return InvalidInput("rational fit: the inverse-quadratic form needs y > 0");
    zmin = std::min(zmin, z_um[i]);
    zmax = std::max(zmax, z_um[i]);
    ymax = std::max(ymax, std::abs(y[i]));
    zsum += z_um[i];
  }
  if (!(zmax > zmin)) return Refused("rational fit: all samples at the same z");
  if (!(ymax > 0)) return Refused("rational fit: all observations are zero");
  RationalModel m;
  m.form = options.form;
  m.z_center_um = zsum / n;
  m.z_scale_um = 0.5 * (zmax - zmin);
  m.y_scale = ymax;
  Eigen::MatrixXd a(n, k);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const double z = (z_um[i] - m.z_center_um) / m.z_scale_um;
    const double g = y[i] / m.y_scale;
    if (five) {
      a.row(i) << z * z, z, 1.0, -g * z, -g;  // eq. 4.35
      b[i] = g * z * z;
    } else {
      a.row(i) << g * z * z, g * z, g;  // eq. 4.41
      b[i] = 1.0;
    }
  }
  // eq. 4.39: p = (AᵀA + λI)⁻¹ Aᵀ b.
  Eigen::MatrixXd ata = a.transpose() * a;
  ata.diagonal().array() += options.tikhonov_lambda;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(ata);
  if (ldlt.info() != Eigen::Success) return Refused("rational fit: singular normal equations");
  Eigen::VectorXd p = ldlt.solve(a.transpose() * b);
  if (!p.allFinite()) return Refused("rational fit: degenerate solution");
  m.coeffs.assign(p.data(), p.data() + k);
  double ss = 0;
  for (int i = 0; i < n; ++i) {
    const double e = y[i] - m.Evaluate(z_um[i]);
    ss += e * e;
  }
  m.rms_residual = std::sqrt(ss / n);
  m.num_samples = n;
  if (!std::isfinite(m.rms_residual)) return Refused("rational fit: model has a pole in the data range");
  return m;
}

Result<double> RationalJacobian(std::span<const ZGSample> history, double z_um,
                                const RationalFitOptions& options, int max_samples) {
  if (max_samples < 0) return InvalidInput("max_samples must be >= 0");
  const size_t start =
      max_samples > 0 && history.size() > static_cast<size_t>(max_samples) ? history.size() - max_samples : 0;
  std::vector<double> z, g;
  for (size_t i = start; i < history.size(); ++i) {
    z.push_back(history[i].z_um);
    g.push_back(history[i].g);
  }
  auto m = FitRational(z, g, options);
  if (!m.ok()) return m.status();
  const double d = m->Derivative(z_um);
  if (!std::isfinite(d)) return Refused("rational Jacobian: not finite at this z");
  return d;
}

}  // namespace semvs::dfd
