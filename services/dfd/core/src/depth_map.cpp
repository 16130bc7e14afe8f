#include "semvs/dfd/depth_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "internal.h"

namespace semvs::dfd {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

bool IsLocalFunction(SharpnessFunction f) {
  switch (f) {
    case SharpnessFunction::kTenengrad:
    case SharpnessFunction::kSquaredGradient:
    case SharpnessFunction::kBrenner:
    case SharpnessFunction::kThresholdAbsoluteGradient:
    case SharpnessFunction::kNormalizedVariance:
      return true;
    default:
      return false;
  }
}

// Per-pixel terms (I(x+k,y) − I(x,y))^p of eq. 4.2–4.5 (terms ≥ θ dropped, 0 in the last k columns).
cv::Mat HorizontalDifferenceTerms(const cv::Mat& f, int k, int p, double theta) {
  cv::Mat out(f.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < f.rows; ++y) {
    const float* row = f.ptr<float>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x + k < f.cols; ++x) {
      const float d = std::abs(row[x + k] - row[x]);
      const float term = p == 1 ? d : d * d;
      o[x] = term < theta ? term : 0.f;
    }
  }
  return out;
}

cv::Mat WindowMean(const cv::Mat& terms, int window_px) {
  cv::Mat out;
  cv::boxFilter(terms, out, CV_32F, cv::Size(window_px, window_px), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  return out;
}

// Local normalised variance (eq. 4.9 on the window): (mean(I²) − μ²) / μ.
cv::Mat LocalNormalizedVariance(const cv::Mat& f, int window_px) {
  const cv::Mat mu = WindowMean(f, window_px);
  const cv::Mat mu2 = WindowMean(f.mul(f), window_px);
  cv::Mat var = mu2 - mu.mul(mu);
  cv::Mat out(f.size(), CV_32F);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      const float m = mu.at<float>(y, x);
      out.at<float>(y, x) = m > 1e-6f ? std::max(0.f, var.at<float>(y, x)) / m : 0.f;
    }
  return out;
}

struct PeakResult {
  bool ok = false;
  double z_um = 0;
};

// Least-squares parabola through (z_j, y_j), j in [0, count); its vertex when
// it opens downwards and lies within [z_0, z_{count-1}]. z0 centres the fit.
PeakResult FitVertex(const double* z, const double* y, int count, double z0) {
  double s[5] = {0, 0, 0, 0, 0}, t[3] = {0, 0, 0};
  for (int j = 0; j < count; ++j) {
    const double u = z[j] - z0;
    double p = 1;
    for (int k = 0; k < 5; ++k, p *= u) {
      s[k] += p;
      if (k < 3) t[k] += p * y[j];
    }
  }
  // Normal equations for y = c0 + c1 u + c2 u².
  cv::Matx33d a(s[0], s[1], s[2], s[1], s[2], s[3], s[2], s[3], s[4]);
  cv::Vec3d c;
  if (!cv::solve(a, cv::Vec3d(t[0], t[1], t[2]), c, cv::DECOMP_LU)) return {};
  if (!(c[2] < 0)) return {};
  const double u = -c[1] / (2 * c[2]);
  if (!(u >= z[0] - z0 && u <= z[count - 1] - z0)) return {};
  return {true, z0 + u};
}

// The refined peak of one focus curve f[0..n) around its maximum i_max.
PeakResult RefinePeak(const std::vector<double>& z, const double* f, int i_max, const DepthMapOptions& o) {
  const int n = static_cast<int>(z.size());
  if (i_max <= 0 || i_max >= n - 1) return {};
  const int lo = std::max(0, i_max - o.fit_half_width_frames);
  const int hi = std::min(n - 1, i_max + o.fit_half_width_frames);
  if (o.fit == PeakFit::kParabolic) return FitVertex(z.data() + lo, f + lo, hi - lo + 1, z[i_max]);
  double logf[64];  // fit_half_width_frames ≤ 20
  const double floor_v = f[i_max] * 1e-9 + 1e-30;
  for (int j = lo; j <= hi; ++j) logf[j - lo] = std::log(std::max(f[j], floor_v));
  return FitVertex(z.data() + lo, logf, hi - lo + 1, z[i_max]);
}

// Robust frame-to-frame noise of a curve: MAD of its second differences,
// scaled to the standard deviation of one sample (var(d) = 1.5 σ² for steps of one frame).
double CurveNoise(const double* f, int n, std::vector<double>* scratch) {
  scratch->clear();
  for (int i = 1; i + 1 < n; ++i) scratch->push_back(std::abs(f[i] - 0.5 * (f[i - 1] + f[i + 1])));
  auto mid = scratch->begin() + scratch->size() / 2;
  std::nth_element(scratch->begin(), mid, scratch->end());
  return 1.4826 * *mid / std::sqrt(1.5);
}

Status CheckSweep(const std::vector<FocusSweepFrame>& sweep, const DepthMapOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("depth map options: " + why);
  if (static_cast<int>(sweep.size()) < options.min_frames)
    return InvalidInput("a depth map needs at least " + std::to_string(options.min_frames) + " frames, got " +
                        std::to_string(sweep.size()));
  if (sweep.size() > 256) return InvalidInput("a depth map takes at most 256 frames");
  for (size_t i = 0; i < sweep.size(); ++i) {
    if (sweep[i].image.empty() || sweep[i].image.channels() != 1)
      return InvalidInput("frame " + std::to_string(i) + " is empty or not single-channel");
    if (sweep[i].image.size() != sweep[0].image.size())
      return InvalidInput("frame " + std::to_string(i) + " differs in size from the first");
    if (!std::isfinite(sweep[i].z_um)) return InvalidInput("frame " + std::to_string(i) + " has a non-finite z");
    if (i > 0 && !(sweep[i].z_um > sweep[i - 1].z_um))
      return InvalidInput("z must increase strictly along the sweep (frame " + std::to_string(i) + ")");
  }
  if (std::min(sweep[0].image.cols, sweep[0].image.rows) < options.window_px)
    return InvalidInput("frames are smaller than the window");
  return Status::Ok();
}

// Whole-frame focus curve (mean of each local map) and its refined peak.
Result<double> BestFocus(const std::vector<cv::Mat>& measures, const std::vector<double>& z,
                         const DepthMapOptions& options) {
  std::vector<double> g(measures.size());
  for (size_t i = 0; i < measures.size(); ++i) g[i] = cv::mean(measures[i])[0];
  const int i_max = static_cast<int>(std::max_element(g.begin(), g.end()) - g.begin());
  std::vector<double> scratch;
  const double prominence = g[i_max] - *std::min_element(g.begin(), g.end());
  const double noise = CurveNoise(g.data(), static_cast<int>(g.size()), &scratch);
  if (!(prominence >= options.min_snr * noise)) {
    std::ostringstream oss;
    oss << "no focus information: the whole-frame focus curve varies by " << prominence << ", less than min_snr ("
        << options.min_snr << ") times its noise " << noise;
    return Refused(oss.str());
  }
  const PeakResult p = RefinePeak(z, g.data(), i_max, options);
  if (!p.ok) {
    std::ostringstream oss;
    oss << "the whole-frame focus measure peaks at the sweep's " << (i_max == 0 ? "first" : "last")
        << " frame (z " << z[i_max] << " um) or has no refinable peak: the sweep does not straddle the focus";
    return Refused(oss.str());
  }
  return p.z_um;
}

}  // namespace

std::string_view ToString(PeakFit f) { return f == PeakFit::kGaussian ? "gaussian" : "parabolic"; }

Result<PeakFit> ParsePeakFit(std::string_view name) {
  if (name == "gaussian") return PeakFit::kGaussian;
  if (name == "parabolic") return PeakFit::kParabolic;
  return InvalidInput("unknown peak fit '" + std::string(name) + "' (gaussian | parabolic)");
}

bool DepthMapOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!IsLocalFunction(function))
    return fail("function must be one of tenengrad, squared_gradient, brenner, threshold_absolute_gradient, "
                "normalized_variance (sums of local terms)");
  if (!sharpness.IsValid(why)) return false;
  if (window_px < 3 || window_px % 2 == 0 || window_px > 255) return fail("window_px must be odd, 3..255");
  if (fit_half_width_frames < 1 || fit_half_width_frames > 20) return fail("fit_half_width_frames must be 1..20");
  if (!(min_snr > 0) || !std::isfinite(min_snr)) return fail("min_snr must be > 0");
  if (min_frames < 5) return fail("min_frames must be >= 5");
  return true;
}

Result<cv::Mat> LocalFocusMeasure(const cv::Mat& image, const DepthMapOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("depth map options: " + why);
  auto f = PrefilterRoi(image, {}, options.sharpness.prefilter);
  if (!f.ok()) return f.status();
  const double theta = options.sharpness.threshold;
  switch (options.function) {
    case SharpnessFunction::kTenengrad: {
      cv::Mat gx, gy;
      cv::Sobel(*f, gx, CV_32F, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
      cv::Sobel(*f, gy, CV_32F, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
      return WindowMean(gx.mul(gx) + gy.mul(gy), options.window_px);
    }
    case SharpnessFunction::kSquaredGradient:
      return WindowMean(HorizontalDifferenceTerms(*f, 1, 2, theta), options.window_px);
    case SharpnessFunction::kBrenner:
      return WindowMean(HorizontalDifferenceTerms(*f, 2, 2, theta), options.window_px);
    case SharpnessFunction::kThresholdAbsoluteGradient:
      return WindowMean(HorizontalDifferenceTerms(*f, 1, 1, theta), options.window_px);
    case SharpnessFunction::kNormalizedVariance:
      return LocalNormalizedVariance(*f, options.window_px);
    default:
      return InvalidInput("not a local sharpness function");
  }
}

Result<DepthMap> EstimateDepthMap(const std::vector<FocusSweepFrame>& sweep, const DepthMapOptions& options) {
  if (Status s = CheckSweep(sweep, options); !s.ok()) return s;
  const int n = static_cast<int>(sweep.size());
  std::vector<double> z(n);
  std::vector<cv::Mat> measures(n);
  for (int i = 0; i < n; ++i) {
    z[i] = sweep[i].z_um;
    auto m = LocalFocusMeasure(sweep[i].image, options);
    if (!m.ok()) return Status(m.status().code(), "frame " + std::to_string(i) + ": " + m.status().message());
    measures[i] = std::move(m).value();
  }
  auto best = BestFocus(measures, z, options);
  if (!best.ok()) return best.status();
  const cv::Size size = sweep[0].image.size();
  DepthMap out;
  out.frames = n;
  out.best_focus_z_um = *best;
  out.height_um = cv::Mat(size, CV_32F, cv::Scalar(kNaN));
  out.peak_z_um = cv::Mat(size, CV_32F, cv::Scalar(kNaN));
  out.confidence = cv::Mat(size, CV_32F, cv::Scalar(0));
  out.mask = cv::Mat(size, CV_8U, cv::Scalar(0));
  std::vector<double> curve(n), scratch;
  std::vector<const float*> rows(n);
  int valid = 0;
  for (int y = 0; y < size.height; ++y) {
    for (int i = 0; i < n; ++i) rows[i] = measures[i].ptr<float>(y);
    for (int x = 0; x < size.width; ++x) {
      for (int i = 0; i < n; ++i) curve[i] = rows[i][x];
      const auto [mn, mx] = std::minmax_element(curve.begin(), curve.end());
      const double noise = CurveNoise(curve.data(), n, &scratch);
      const double snr = (*mx - *mn) / std::max(noise, 1e-12 * std::abs(*mx) + 1e-30);
      if (!(snr >= options.min_snr)) {
        ++out.masked_no_texture;
        continue;
      }
      const PeakResult p = RefinePeak(z, curve.data(), static_cast<int>(mx - curve.begin()), options);
      if (!p.ok) {
        ++out.masked_unbracketed;
        continue;
      }
      out.peak_z_um.at<float>(y, x) = static_cast<float>(p.z_um);
      out.height_um.at<float>(y, x) = static_cast<float>(out.best_focus_z_um - p.z_um);
      out.confidence.at<float>(y, x) = static_cast<float>(1.0 - options.min_snr / snr);
      out.mask.at<uint8_t>(y, x) = 255;
      ++valid;
    }
  }
  out.coverage = static_cast<double>(valid) / (static_cast<double>(size.area()));
  return out;
}

}  // namespace semvs::dfd
