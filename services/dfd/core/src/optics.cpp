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


// Residual of the best affine match a·x + b to y, per pixel, over the
// non-zero pixels of `mask` (all pixels when it is empty).
double AffineResidual(const cv::Mat& x, const cv::Mat& y, const cv::Mat& mask = {}) {
  cv::Scalar mx, sx, my, sy;
  cv::meanStdDev(x, mx, sx, mask);
  cv::meanStdDev(y, my, sy, mask);
  const double cov = (mask.empty() ? x.dot(y) / static_cast<double>(x.total()) : cv::mean(x.mul(y), mask)[0]) -
                     mx[0] * my[0];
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

// Pixels at the type's limits (a clipped detector: 0 and 255 for CV_8U, 0
// and 65535 for CV_16U) as a CV_8U mask; empty when there are none (or for
// floating-point images, which are not clipped). With `features_only`, only
// clipped pixels with at least two clipped 8-neighbours: a clipped feature
// (an edge or a blob whose signal exceeds full scale), not the isolated
// pixels where noise on a bright but unclipped area crossed the limit (the
// rig's white squares at a fast scan: 1.5 % of the pixels, scattered; their
// lost tail is a few grey levels, which the affine grey map absorbs).
cv::Mat SaturatedMask(const cv::Mat& img, bool features_only) {
  double hi = 0;
  if (img.depth() == CV_8U) hi = 255;
  else if (img.depth() == CV_16U) hi = 65535;
  else return {};
  cv::Mat m = (img <= 0) | (img >= hi);
  if (cv::countNonZero(m) == 0) return {};
  if (features_only) {
    cv::Mat count;
    cv::boxFilter(m / 255, count, CV_8U, cv::Size(3, 3), cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
    m &= (count >= 3);
    if (cv::countNonZero(m) == 0) return {};
  }
  return m;
}

// The blur match of one current frame against the reference. A clipped
// pixel breaks the linear model current = a·(G_s ∗ reference) + b: the
// current frame's own clipped pixels, and every pixel within 3 s + 1 px of a
// clipped feature of the reference (G_s spreads the clipped value there), are
// left out of the residual. (Measured on the membrane at 1000x, where 1.1–1.7 % of the pixels
// of a sweep saturate on bright wrinkle edges: with them, σ² read 18 % low at
// 3 px of blur and the aperture 81 µm for 90.)
class BlurMatcher {
 public:
  BlurMatcher(const cv::Mat& reference, const cv::Mat& current, const cv::Rect& inner)
      : inner_(inner), ref_sat_(SaturatedMask(reference, true)), cur_sat_(SaturatedMask(current, false)) {
    reference.convertTo(r_, CV_32F);
    current.convertTo(c_, CV_32F);
  }
  bool clipped() const { return !ref_sat_.empty() || !cur_sat_.empty(); }

  // The pixels of the inner region (current-frame coordinates) the match
  // uses at blur s and reference shift d; empty: all of them.
  cv::Mat Mask(double s_px, cv::Point d) const {
    if (!clipped()) return {};
    cv::Mat keep(inner_.size(), CV_8U, cv::Scalar(255));
    if (!cur_sat_.empty()) keep.setTo(0, cur_sat_(inner_));
    if (!ref_sat_.empty()) keep.setTo(0, NearRefSaturated(s_px)(inner_ + d));
    return keep;
  }
  double Residual(double s_px, cv::Point d, const cv::Mat& mask) const {
    return AffineResidual(Blurred(r_, s_px)(inner_ + d), c_(inner_), mask);
  }
  // Golden-section search of the residual over s in [lo, hi] at a fixed shift and mask.
  double Search(double lo, double hi, cv::Point d, const cv::Mat& mask) const {
    const double phi = 0.5 * (std::sqrt(5.0) - 1);
    double a = lo, b = hi;
    double x1 = b - phi * (b - a), x2 = a + phi * (b - a);
    double f1 = Residual(x1, d, mask), f2 = Residual(x2, d, mask);
    while (b - a > 0.01) {
      if (f1 < f2) {
        b = x2, x2 = x1, f2 = f1;
        x1 = b - phi * (b - a);
        f1 = Residual(x1, d, mask);
      } else {
        a = x1, x1 = x2, f1 = f2;
        x2 = a + phi * (b - a);
        f2 = Residual(x2, d, mask);
      }
    }
    return 0.5 * (a + b);
  }
  // The best whole-pixel shift of the reference within ±range px at blur s.
  cv::Point BestShift(double s_px, int range) const {
    const cv::Mat b = Blurred(r_, s_px);
    cv::Point best{0, 0};
    double best_res = AffineResidual(b(inner_), c_(inner_), Mask(s_px, best));
    for (int dy = -range; dy <= range; ++dy)
      for (int dx = -range; dx <= range; ++dx) {
        const double res = AffineResidual(b(inner_ + cv::Point(dx, dy)), c_(inner_), Mask(s_px, {dx, dy}));
        if (res < best_res) best_res = res, best = {dx, dy};
      }
    return best;
  }

 private:
  // The reference's clipped pixels dilated by 3 s + 1 px (whole frame; cached per radius).
  const cv::Mat& NearRefSaturated(double s_px) const {
    const int radius = static_cast<int>(std::ceil(3 * s_px)) + 1;
    if (radius != near_radius_) {
      cv::dilate(ref_sat_, near_,
                 cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
      near_radius_ = radius;
    }
    return near_;
  }

  cv::Rect inner_;
  cv::Mat r_, c_, ref_sat_, cur_sat_;
  mutable cv::Mat near_;
  mutable int near_radius_ = -1;
};

// s with the clipped pixels' mask of s itself: re-searched (near the last s)
// until the mask's radius no longer changes. Refused when too few pixels remain.
Result<double> SearchMasked(const BlurMatcher& m, double s_px, double max_sigma_px, cv::Point d, int inner_px) {
  int radius = -1;
  for (int it = 0; it < 4; ++it) {
    const int next_radius = static_cast<int>(std::ceil(3 * s_px)) + 1;
    if (next_radius == radius) break;
    radius = next_radius;
    const cv::Mat mask = m.Mask(s_px, d);
    const int kept = cv::countNonZero(mask);
    if (kept < std::max(1000, inner_px / 20))
      return Refused("blur matching: only " + std::to_string(kept) + " of " + std::to_string(inner_px) +
                     " pixels are clear of saturated pixels at a blur of " + std::to_string(s_px) + " px");
    s_px = m.Search(std::max(0.0, s_px - 1.0), std::min(max_sigma_px, s_px + 1.0), d, mask);
  }
  return s_px;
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
  const BlurMatcher m(reference, current, inner);
  const int inner_px = inner.area();
  // A drifting beam or stage shifts the view along a sweep, and a shift would
  // read as blur: at the blur matched without a shift, the best whole-pixel
  // shift within ±shift_px is found (a local search: periodic targets would
  // fool a global correlation), then the blur is matched again at that shift.
  double s0 = m.Search(0, max_sigma_px, {0, 0}, m.Mask(0, {0, 0}));
  if (m.clipped()) {
    auto s = SearchMasked(m, s0, max_sigma_px, {0, 0}, inner_px);
    if (!s.ok()) return s.status();
    s0 = *s;
  }
  const cv::Point best = m.BestShift(s0, shift_px);
  if (best == cv::Point(0, 0)) return s0;
  const double s1 = m.Search(0, max_sigma_px, best, m.Mask(s0, best));
  return m.clipped() ? SearchMasked(m, s1, max_sigma_px, best, inner_px) : Result<double>(s1);
}


bool OpticsLearningOptions::IsValid(std::string* why) const {
  std::string w;
  if (!(exclusion_dof >= 0 && std::isfinite(exclusion_dof))) w = "exclusion_dof must be >= 0";
  else if (!(max_sigma_px > 0)) w = "max_sigma_px must be > 0";
  else if (min_samples < 4) w = "min_samples must be >= 4 (the σ² fit has 3 coefficients)";
  else if (iterations < 1) w = "iterations must be >= 1";
  else if (!(min_peak_contrast > 1 && std::isfinite(min_peak_contrast))) w = "min_peak_contrast must be > 1";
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
  size_t best = 0, flattest = 0;
  for (size_t i = 1; i < samples.size(); ++i) {
    if (samples[i].g > samples[best].g) best = i;
    if (samples[i].g < samples[flattest].g) flattest = i;
  }
  const cv::Mat& ref = sweep[index[best]].image;
  // A sweep whose G curve has no peak (texture-less: noise alone) has no blur to match.
  if (!(samples[best].g > options.min_peak_contrast * samples[flattest].g))
    return Refused("optics learning: no focus information in the sweep: its sharpest frame (z " +
                   std::to_string(sweep[index[best]].z_um) + " um) has G/px " + std::to_string(samples[best].g) +
                   ", not above " + std::to_string(options.min_peak_contrast) + " x the most blurred frame's " +
                   std::to_string(samples[flattest].g));
  for (size_t i = 0; i < samples.size(); ++i) {
    auto s = MatchBlurSigmaPx(ref, sweep[index[i]].image, options.max_sigma_px + 1);
    if (s.status().code() == StatusCode::kRefused) continue;  // too saturated to match: no σ
    if (!s.ok()) return s.status();
    // At the search's upper end the match is unreliable (blur beyond the range): no σ.
    samples[i].sigma_valid = *s < options.max_sigma_px + 0.95;
    samples[i].sigma_sq_px2 = *s * *s;
  }
  return LearnOptics(samples, working_distance_mm, pixel_size_um, options);
}

}  // namespace semvs::dfd
