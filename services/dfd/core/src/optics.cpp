#include "semvs/dfd/optics.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

namespace semvs::dfd {
namespace {

struct QuadFit {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();  // σ² = c0 + c1 z + c2 z² (z centred)
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double rms = 0;
  int n = 0;
};

// Least squares of σ² on the samples kept by `keep`; z centred on `center`.
QuadFit FitSigmaSq(const std::vector<OpticsSample>& s, double center, const std::vector<bool>& keep) {
  QuadFit f;
  int n = 0;
  for (bool k : keep) n += k ? 1 : 0;
  f.n = n;
  if (n < 4) return f;
  Eigen::MatrixXd a(n, 3);
  Eigen::VectorXd b(n);
  int r = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (!keep[i]) continue;
    const double z = s[i].z_um - center;
    a.row(r) << 1.0, z, z * z;
    b(r++) = s[i].sigma_sq_px2;
  }
  const Eigen::Matrix3d ata = a.transpose() * a;
  f.c = ata.ldlt().solve(a.transpose() * b);
  const double rss = (a * f.c - b).squaredNorm();
  const double var = rss / std::max(1, n - 3);
  f.cov = var * ata.inverse();
  f.rms = std::sqrt(rss / n);
  return f;
}

// Peak of g: the sharpest sample, refined by a parabola through its neighbours.
double GPeak(const std::vector<OpticsSample>& s) {
  std::vector<size_t> order(s.size());
  for (size_t i = 0; i < s.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s[a].z_um < s[b].z_um; });
  size_t best = 0;
  for (size_t i = 1; i < order.size(); ++i)
    if (s[order[i]].g > s[order[best]].g) best = i;
  if (best == 0 || best + 1 >= order.size()) return s[order[best]].z_um;
  const double z0 = s[order[best - 1]].z_um, z1 = s[order[best]].z_um, z2 = s[order[best + 1]].z_um;
  const double g0 = s[order[best - 1]].g, g1 = s[order[best]].g, g2 = s[order[best + 1]].g;
  const double den = (z0 - z1) * (z0 - z2) * (z1 - z2);
  const double a = (z2 * (g1 - g0) + z1 * (g0 - g2) + z0 * (g2 - g1)) / den;
  const double b = (z2 * z2 * (g0 - g1) + z1 * z1 * (g2 - g0) + z0 * z0 * (g1 - g2)) / den;
  if (!(a < 0)) return z1;
  return std::clamp(-b / (2 * a), z0, z2);
}

double MedianStep(const std::vector<OpticsSample>& s) {
  std::vector<double> z;
  for (const auto& x : s) z.push_back(x.z_um);
  std::sort(z.begin(), z.end());
  std::vector<double> d;
  for (size_t i = 1; i < z.size(); ++i) d.push_back(z[i] - z[i - 1]);
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}


// Residual of the best affine match a·x + b to y, per pixel.
double AffineResidual(const cv::Mat& x, const cv::Mat& y) {
  cv::Scalar mx, sx, my, sy;
  cv::meanStdDev(x, mx, sx);
  cv::meanStdDev(y, my, sy);
  const double n = static_cast<double>(x.total());
  const double cov = x.dot(y) / n - mx[0] * my[0];
  const double var_x = sx[0] * sx[0], var_y = sy[0] * sy[0];
  if (!(var_x > 0)) return var_y;
  return var_y - cov * cov / var_x;
}

cv::Mat Blurred(const cv::Mat& ref, double s_px) {
  if (s_px < 0.05) return ref;
  cv::Mat out;
  cv::GaussianBlur(ref, out, cv::Size(0, 0), s_px, s_px, cv::BORDER_REFLECT);
  return out;
}

// The current frame's interior against the blurred reference shifted by (dx, dy) px.
double MatchResidual(const cv::Mat& ref, const cv::Mat& cur, double s_px, const cv::Rect& inner, cv::Point d) {
  return AffineResidual(Blurred(ref, s_px)(inner + d), cur(inner));
}

// Golden-section search of the residual over s in [0, s_max] at a fixed shift.
double SearchSigma(const cv::Mat& r, const cv::Mat& c, double s_max, const cv::Rect& inner, cv::Point d) {
  const double phi = 0.5 * (std::sqrt(5.0) - 1);
  double a = 0, b = s_max;
  double x1 = b - phi * (b - a), x2 = a + phi * (b - a);
  double f1 = MatchResidual(r, c, x1, inner, d), f2 = MatchResidual(r, c, x2, inner, d);
  while (b - a > 0.01) {
    if (f1 < f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - phi * (b - a);
      f1 = MatchResidual(r, c, x1, inner, d);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + phi * (b - a);
      f2 = MatchResidual(r, c, x2, inner, d);
    }
  }
  return 0.5 * (a + b);
}

}  // namespace

Result<double> MatchBlurSigmaPx(const cv::Mat& reference, const cv::Mat& current, double max_sigma_px) {
  if (reference.empty() || reference.size() != current.size() || reference.channels() != 1 ||
      current.channels() != 1)
    return InvalidInput("blur matching needs two single-channel images of the same size");
  if (!(max_sigma_px > 0)) return InvalidInput("blur matching: max_sigma_px must be > 0");
  const int shift_px = 3;  // drift between the frames of a sweep searched within ± this
  const int margin = static_cast<int>(std::ceil(3 * max_sigma_px)) + 1 + shift_px;
  if (reference.cols <= 4 * margin || reference.rows <= 4 * margin)
    return InvalidInput("blur matching: image too small for a blur of " + std::to_string(max_sigma_px) + " px");
  const cv::Rect inner(margin, margin, reference.cols - 2 * margin, reference.rows - 2 * margin);
  cv::Mat r, c;
  reference.convertTo(r, CV_32F);
  current.convertTo(c, CV_32F);
  // A drifting beam or stage shifts the view along a sweep, and a shift would
  // read as blur: at the blur matched without a shift, the best whole-pixel
  // shift within ±shift_px is found (a local search: periodic targets would
  // fool a global correlation), then the blur is matched again at that shift.
  const double s0 = SearchSigma(r, c, max_sigma_px, inner, {0, 0});
  const cv::Mat b0 = Blurred(r, s0);
  cv::Point best{0, 0};
  double best_res = AffineResidual(b0(inner), c(inner));
  for (int dy = -shift_px; dy <= shift_px; ++dy)
    for (int dx = -shift_px; dx <= shift_px; ++dx) {
      const double res = AffineResidual(b0(inner + cv::Point(dx, dy)), c(inner));
      if (res < best_res) best_res = res, best = {dx, dy};
    }
  return best == cv::Point(0, 0) ? s0 : SearchSigma(r, c, max_sigma_px, inner, best);
}

namespace {
}  // namespace

bool OpticsLearningOptions::IsValid(std::string* why) const {
  std::string w;
  if (!(exclusion_dof >= 0 && std::isfinite(exclusion_dof))) w = "exclusion_dof must be >= 0";
  else if (!(max_sigma_px > 0)) w = "max_sigma_px must be > 0";
  else if (min_samples < 4) w = "min_samples must be >= 4 (the σ² fit has 3 coefficients)";
  else if (iterations < 1) w = "iterations must be >= 1";
  if (why) *why = w;
  return w.empty();
}

double LearnedOptics::SideSignificance(double z_um) const {
  return std::abs(z_um - focus_z_um) / std::max(focus_z_std_um, 1e-9);
}

double LearnedOptics::DepthOfFieldUmAt(double wd_mm, double pixel_um) const {
  return 2.0 * pixel_um * wd_mm * 1000.0 / aperture_radius_um;
}

Result<LearnedOptics> LearnOptics(const std::vector<OpticsSample>& samples, double working_distance_mm,
                                  double pixel_size_um, const OpticsLearningOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("optics learning options: " + why);
  if (!(working_distance_mm > 0 && pixel_size_um > 0))
    return InvalidInput("optics learning needs the sweep's working distance and pixel size > 0");
  for (const auto& s : samples)
    if (!std::isfinite(s.z_um) || !std::isfinite(s.g) || (s.sigma_valid && !std::isfinite(s.sigma_sq_px2)))
      return InvalidInput("optics learning: non-finite sample");
  if (samples.size() < static_cast<size_t>(options.min_samples))
    return Refused("optics learning: " + std::to_string(samples.size()) + " samples, need " +
                   std::to_string(options.min_samples));
  LearnedOptics o;
  o.working_distance_mm = working_distance_mm;
  o.pixel_size_um = pixel_size_um;
  o.g_peak_z_um = GPeak(samples);
  // Start from the G peak with no exclusion, then exclude around the fitted z0.
  double center = o.g_peak_z_um, exclusion_um = 0;
  const double max_sq = options.max_sigma_px * options.max_sigma_px;
  QuadFit fit;
  for (int it = 0; it <= options.iterations; ++it) {
    std::vector<bool> keep(samples.size());
    for (size_t i = 0; i < samples.size(); ++i)
      keep[i] = samples[i].sigma_valid && samples[i].sigma_sq_px2 <= max_sq &&
                std::abs(samples[i].z_um - center) >= exclusion_um;
    QuadFit next = FitSigmaSq(samples, center, keep);
    if (next.n < options.min_samples || !(next.c(2) > 0)) {
      if (it == 0)
        return Refused("optics learning: the σ² fit has " + std::to_string(next.n) +
                       " usable samples or no curvature (does the sweep cross focus?)");
      break;  // keep the previous, wider fit
    }
    fit = next;
    const double k = std::sqrt(fit.c(2));
    center += -fit.c(1) / (2 * fit.c(2));
    exclusion_um = options.exclusion_dof / k;
  }
  const double c1 = fit.c(1), c2 = fit.c(2);
  const double k = std::sqrt(c2);
  // z0 was re-centred after the last fit: its offset in that fit's frame is −c1/(2 c2).
  const double dz_dc1 = -1 / (2 * c2), dz_dc2 = c1 / (2 * c2 * c2);
  const double var_z = dz_dc1 * dz_dc1 * fit.cov(1, 1) + dz_dc2 * dz_dc2 * fit.cov(2, 2) +
                       2 * dz_dc1 * dz_dc2 * fit.cov(1, 2);
  o.slope_px_per_um = k;
  o.slope_std_px_per_um = std::sqrt(std::max(0.0, fit.cov(2, 2))) / (2 * k);
  o.focus_z_um = center;
  o.focus_z_std_um = std::sqrt(std::max(0.0, var_z));
  const double step = MedianStep(samples);
  o.g_peak_offset_um = o.g_peak_z_um - o.focus_z_um;
  o.g_peak_offset_std_um = std::sqrt(o.focus_z_std_um * o.focus_z_std_um + step * step / 12.0);
  o.depth_of_field_um = 1.0 / k;
  o.depth_of_field_std_um = o.slope_std_px_per_um / (k * k);
  o.aperture_radius_um = 2.0 * k * working_distance_mm * 1000.0 * pixel_size_um;
  o.aperture_radius_std_um = o.aperture_radius_um * o.slope_std_px_per_um / k;
  o.samples_used = fit.n;
  o.sigma_sq_residual_px2 = fit.rms;
  return o;
}

Result<LearnedOptics> LearnOpticsFromSweep(const std::vector<SweepImage>& sweep, double working_distance_mm,
                                           double pixel_size_um, const OpticsLearningOptions& options,
                                           const GradientOptions& gradient) {
  if (sweep.empty()) return InvalidInput("optics learning: empty sweep");
  std::vector<OpticsSample> samples;
  std::vector<size_t> index;  // sweep frame of each sample
  for (size_t i = 0; i < sweep.size(); ++i) {
    GradientOptions go = gradient;
    go.refuse_textureless = false;  // a strongly blurred frame is still a sample of the curve
    auto g = ComputeGradientFeature(sweep[i].image, {}, go);
    if (!g.ok()) return g.status();
    samples.push_back({sweep[i].z_um, g->g_per_pixel, false, 0});
    index.push_back(i);
  }
  size_t best = 0;
  for (size_t i = 1; i < samples.size(); ++i)
    if (samples[i].g > samples[best].g) best = i;
  const cv::Mat& ref = sweep[index[best]].image;
  for (size_t i = 0; i < samples.size(); ++i) {
    auto s = MatchBlurSigmaPx(ref, sweep[index[i]].image, options.max_sigma_px + 1);
    if (!s.ok()) return s.status();
    // At the search's upper end the match is unreliable (blur beyond the range): no σ.
    samples[i].sigma_valid = *s < options.max_sigma_px + 0.95;
    samples[i].sigma_sq_px2 = *s * *s;
  }
  return LearnOptics(samples, working_distance_mm, pixel_size_um, options);
}

}  // namespace semvs::dfd
