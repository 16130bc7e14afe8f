#include "semvs/dfd/sharpness.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "internal.h"

namespace semvs::dfd {
namespace {

constexpr std::array<SharpnessFunction, kNumSharpnessFunctions> kAll = {
    SharpnessFunction::kThresholdAbsoluteGradient, SharpnessFunction::kSquaredGradient,
    SharpnessFunction::kBrenner,                   SharpnessFunction::kTenengrad,
    SharpnessFunction::kGaussianDerivative,        SharpnessFunction::kNormalizedVariance,
    SharpnessFunction::kVollathF4,                 SharpnessFunction::kVollathF5,
    SharpnessFunction::kRange,                     SharpnessFunction::kEntropy};

// Σ over rows of Σ_x f(I(x+k,y) − I(x,y)) for terms |ΔI|^p < θ (eq. 4.2).
double HorizontalDifference(const cv::Mat& f, int k, int p, double theta) {
  double total = 0;
  for (int y = 0; y < f.rows; ++y) {
    const float* row = f.ptr<float>(y);
    double acc = 0;
    for (int x = 0; x + k < f.cols; ++x) {
      const double d = std::abs(static_cast<double>(row[x + k]) - row[x]);
      const double term = p == 1 ? d : d * d;
      if (term < theta) acc += term;
    }
    total += acc;
  }
  return total;
}

// Σ_y Σ_x I(x,y) I(x+k,y).
double HorizontalProduct(const cv::Mat& f, int k) {
  double total = 0;
  for (int y = 0; y < f.rows; ++y) {
    const float* row = f.ptr<float>(y);
    double acc = 0;
    for (int x = 0; x + k < f.cols; ++x) acc += static_cast<double>(row[x]) * row[x + k];
    total += acc;
  }
  return total;
}

double GaussianDerivativeEnergy(const cv::Mat& f, double sigma_px) {
  const int radius = std::max(1, static_cast<int>(std::ceil(3.0 * sigma_px)));
  const int n = 2 * radius + 1;
  cv::Mat g(n, 1, CV_32F), dg(n, 1, CV_32F);
  double gsum = 0, moment = 0;
  for (int i = 0; i < n; ++i) {
    const double x = i - radius;
    const double v = std::exp(-0.5 * x * x / (sigma_px * sigma_px));
    g.at<float>(i) = static_cast<float>(v);
    gsum += v;
  }
  for (int i = 0; i < n; ++i) {
    const double x = i - radius;
    const double gv = g.at<float>(i) / gsum;
    g.at<float>(i) = static_cast<float>(gv);
    dg.at<float>(i) = static_cast<float>(-x * gv);
    moment += x * x * gv;
  }
  dg /= moment;  // unit response to a unit ramp
  cv::Mat gx, gy;
  cv::sepFilter2D(f, gx, CV_32F, dg, g, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  cv::sepFilter2D(f, gy, CV_32F, g, dg, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  // Sum over the pixels whose whole kernel support lies in the ROI.
  if (f.cols <= 2 * radius || f.rows <= 2 * radius) return 0;
  const cv::Rect inner(radius, radius, f.cols - 2 * radius, f.rows - 2 * radius);
  return cv::sum(gx(inner).mul(gx(inner)))[0] + cv::sum(gy(inner).mul(gy(inner)))[0];
}

double Entropy(const cv::Mat& f, int source_depth, int bins_16u) {
  const bool is16 = source_depth == CV_16U;
  const int bins = is16 ? bins_16u : 256;
  const double scale = is16 ? bins / 65536.0 : 1.0;
  std::vector<double> hist(bins, 0.0);
  for (int y = 0; y < f.rows; ++y) {
    const float* row = f.ptr<float>(y);
    for (int x = 0; x < f.cols; ++x) {
      const int b = std::clamp(static_cast<int>(std::lround(row[x] * scale)), 0, bins - 1);
      hist[b] += 1;
    }
  }
  const double n = static_cast<double>(f.total());
  double e = 0;
  for (double h : hist) {
    if (h > 0) {
      const double p = h / n;
      e -= p * std::log2(p);
    }
  }
  return e;
}

Result<SharpnessValue> Evaluate(const cv::Mat& f, int source_depth, const cv::Rect& roi,
                                SharpnessFunction function, const SharpnessOptions& o) {
  const double n = static_cast<double>(f.total());
  SharpnessValue out;
  out.roi = roi;
  bool per_pixel = true;
  switch (function) {
    case SharpnessFunction::kThresholdAbsoluteGradient:
      out.value = HorizontalDifference(f, 1, 1, o.threshold);
      break;
    case SharpnessFunction::kSquaredGradient:
      out.value = HorizontalDifference(f, 1, 2, o.threshold);
      break;
    case SharpnessFunction::kBrenner:
      out.value = HorizontalDifference(f, 2, 2, o.threshold);
      break;
    case SharpnessFunction::kTenengrad:
      out.value = internal::SobelEnergy(f);
      break;
    case SharpnessFunction::kGaussianDerivative:
      out.value = GaussianDerivativeEnergy(f, o.gaussian_derivative_sigma_px);
      break;
    case SharpnessFunction::kNormalizedVariance: {
      cv::Scalar mean, stddev;
      cv::meanStdDev(f, mean, stddev);
      if (!(mean[0] > 0)) return Refused("normalized variance: mean intensity is zero");
      // eq. 4.9 (ERRATA): (1/(MNμ)) Σ (I − μ)² = σ²/μ.
      out.value = stddev[0] * stddev[0] / mean[0];
      per_pixel = false;
      break;
    }
    case SharpnessFunction::kVollathF4:
      out.value = HorizontalProduct(f, 1) - HorizontalProduct(f, 2);
      break;
    case SharpnessFunction::kVollathF5: {
      // eq. 4.11 (ERRATA): Σ I(x,y)I(x+1,y) − MNμ², with MN the number of
      // products in the sum ((M−1)·N), so that a constant image gives 0.
      const double mu = cv::mean(f)[0];
      const double terms = static_cast<double>(f.cols - 1) * f.rows;
      out.value = HorizontalProduct(f, 1) - terms * mu * mu;
      break;
    }
    case SharpnessFunction::kRange: {
      double lo = 0, hi = 0;
      cv::minMaxLoc(f, &lo, &hi);
      out.value = hi - lo;
      per_pixel = false;
      break;
    }
    case SharpnessFunction::kEntropy:
      out.value = Entropy(f, source_depth, o.histogram_bins_16u);
      per_pixel = false;
      break;
  }
  out.value_per_pixel = per_pixel ? out.value / n : out.value;
  return out;
}

}  // namespace

const std::array<SharpnessFunction, kNumSharpnessFunctions>& AllSharpnessFunctions() {
  return kAll;
}

std::string_view ToString(SharpnessFunction f) {
  switch (f) {
    case SharpnessFunction::kThresholdAbsoluteGradient: return "threshold_absolute_gradient";
    case SharpnessFunction::kSquaredGradient: return "squared_gradient";
    case SharpnessFunction::kBrenner: return "brenner";
    case SharpnessFunction::kTenengrad: return "tenengrad";
    case SharpnessFunction::kGaussianDerivative: return "gaussian_derivative";
    case SharpnessFunction::kNormalizedVariance: return "normalized_variance";
    case SharpnessFunction::kVollathF4: return "vollath_f4";
    case SharpnessFunction::kVollathF5: return "vollath_f5";
    case SharpnessFunction::kRange: return "range";
    case SharpnessFunction::kEntropy: return "entropy";
  }
  return "unknown";
}

Result<SharpnessFunction> ParseSharpnessFunction(std::string_view name) {
  for (SharpnessFunction f : kAll) {
    if (ToString(f) == name) return f;
  }
  std::ostringstream oss;
  oss << "unknown sharpness function '" << name << "'; valid:";
  for (SharpnessFunction f : kAll) oss << ' ' << ToString(f);
  return InvalidInput(oss.str());
}

std::string_view ToString(PreFilter f) {
  switch (f) {
    case PreFilter::kNone: return "none";
    case PreFilter::kMedian3: return "median3";
    case PreFilter::kGaussian: return "gaussian";
    case PreFilter::kNonLocalMeans: return "nlm";
  }
  return "unknown";
}

Result<PreFilter> ParsePreFilter(std::string_view name) {
  for (PreFilter f : {PreFilter::kNone, PreFilter::kMedian3, PreFilter::kGaussian,
                      PreFilter::kNonLocalMeans}) {
    if (ToString(f) == name) return f;
  }
  return InvalidInput("unknown pre-filter '" + std::string(name) +
                      "'; valid: none median3 gaussian nlm");
}

bool PreFilterOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(gaussian_sigma_px > 0 && gaussian_sigma_px < 50)) return fail("gaussian_sigma_px must be in (0, 50)");
  if (!(nlm_h > 0)) return fail("nlm_h must be > 0");
  if (nlm_template_px < 3 || nlm_template_px % 2 == 0) return fail("nlm_template_px must be odd and >= 3");
  if (nlm_search_px < nlm_template_px || nlm_search_px % 2 == 0)
    return fail("nlm_search_px must be odd and >= nlm_template_px");
  return true;
}

bool SharpnessOptions::IsValid(std::string* why) const {
  if (!(threshold > 0)) {
    if (why) *why = "threshold must be > 0 (use +inf for the plain forms)";
    return false;
  }
  if (!(gaussian_derivative_sigma_px >= 0.3 && gaussian_derivative_sigma_px <= 20)) {
    if (why) *why = "gaussian_derivative_sigma_px must be in [0.3, 20]";
    return false;
  }
  if (histogram_bins_16u < 2 || histogram_bins_16u > 65536) {
    if (why) *why = "histogram_bins_16u must be in [2, 65536]";
    return false;
  }
  return prefilter.IsValid(why);
}

bool NoiseEstimateOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (patch_px < 3 || patch_px > 15) return fail("patch_px must be in [3, 15]");
  if (stride_px < 1) return fail("stride_px must be >= 1");
  if (!(weak_fraction > 0 && weak_fraction <= 1)) return fail("weak_fraction must be in (0, 1]");
  if (iterations < 1) return fail("iterations must be >= 1");
  return true;
}

namespace internal {

Result<cv::Rect> CheckImageAndRoi(const cv::Mat& image, const cv::Rect& roi, int min_side) {
  if (image.empty()) return InvalidInput("empty image");
  if (image.channels() != 1) return InvalidInput("image must have one channel");
  if (image.dims != 2) return InvalidInput("image must be 2-D");
  const cv::Rect full(0, 0, image.cols, image.rows);
  const cv::Rect r = roi.area() == 0 && roi.x == 0 && roi.y == 0 ? full : roi;
  if (r.width <= 0 || r.height <= 0 || (r & full) != r) {
    std::ostringstream oss;
    oss << "ROI " << r.x << ',' << r.y << ' ' << r.width << 'x' << r.height
        << " is not inside the " << image.cols << 'x' << image.rows << " image";
    return InvalidInput(oss.str());
  }
  if (r.width < min_side || r.height < min_side) {
    std::ostringstream oss;
    oss << "ROI " << r.width << 'x' << r.height << " is smaller than " << min_side << 'x'
        << min_side;
    return InvalidInput(oss.str());
  }
  return r;
}

double SobelEnergy(const cv::Mat& f) {
  double total = 0;
  for (int y = 1; y + 1 < f.rows; ++y) {
    const float* a = f.ptr<float>(y - 1);
    const float* b = f.ptr<float>(y);
    const float* c = f.ptr<float>(y + 1);
    float acc = 0;
    for (int x = 1; x + 1 < f.cols; ++x) {
      const float gx = (a[x + 1] - a[x - 1]) + 2.f * (b[x + 1] - b[x - 1]) + (c[x + 1] - c[x - 1]);
      const float gy = (a[x - 1] + 2.f * a[x] + a[x + 1]) - (c[x - 1] + 2.f * c[x] + c[x + 1]);
      acc += gx * gx + gy * gy;
    }
    total += acc;
  }
  return total;
}

}  // namespace internal

Result<cv::Mat> PrefilterRoi(const cv::Mat& image, const cv::Rect& roi,
                             const PreFilterOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("pre-filter options: " + why);
  auto r = internal::CheckImageAndRoi(image, roi, 1);
  if (!r.ok()) return r.status();
  const cv::Mat src = image(*r);
  cv::Mat out;
  switch (options.filter) {
    case PreFilter::kNone:
      src.convertTo(out, CV_32F);
      break;
    case PreFilter::kMedian3: {
      cv::Mat tmp;
      if (src.depth() == CV_8U || src.depth() == CV_16U || src.depth() == CV_32F) {
        cv::medianBlur(src, tmp, 3);
      } else {
        src.convertTo(tmp, CV_32F);
        cv::medianBlur(tmp.clone(), tmp, 3);
      }
      tmp.convertTo(out, CV_32F);
      break;
    }
    case PreFilter::kGaussian: {
      cv::Mat f;
      src.convertTo(f, CV_32F);
      cv::GaussianBlur(f, out, cv::Size(), options.gaussian_sigma_px, options.gaussian_sigma_px,
                       cv::BORDER_REPLICATE);
      break;
    }
    case PreFilter::kNonLocalMeans: {
      cv::Mat tmp;
      if (src.depth() == CV_8U) {
        cv::fastNlMeansDenoising(src, tmp, options.nlm_h, options.nlm_template_px,
                                 options.nlm_search_px);
      } else if (src.depth() == CV_16U) {
        std::vector<float> h = {options.nlm_h};
        cv::fastNlMeansDenoising(src, tmp, h, options.nlm_template_px, options.nlm_search_px,
                                 cv::NORM_L1);
      } else {
        return InvalidInput("non-local means needs an 8-bit or 16-bit image");
      }
      tmp.convertTo(out, CV_32F);
      break;
    }
  }
  return out;
}

Result<SharpnessValue> Sharpness(const cv::Mat& image, const cv::Rect& roi,
                                 SharpnessFunction function, const SharpnessOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("sharpness options: " + why);
  auto r = internal::CheckImageAndRoi(image, roi, 3);
  if (!r.ok()) return r.status();
  auto f = PrefilterRoi(image, *r, options.prefilter);
  if (!f.ok()) return f.status();
  return Evaluate(*f, image.depth(), *r, function, options);
}

Result<std::array<SharpnessValue, kNumSharpnessFunctions>> AllSharpness(
    const cv::Mat& image, const cv::Rect& roi, const SharpnessOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("sharpness options: " + why);
  auto r = internal::CheckImageAndRoi(image, roi, 3);
  if (!r.ok()) return r.status();
  auto f = PrefilterRoi(image, *r, options.prefilter);
  if (!f.ok()) return f.status();
  std::array<SharpnessValue, kNumSharpnessFunctions> out;
  for (int i = 0; i < kNumSharpnessFunctions; ++i) {
    auto v = Evaluate(*f, image.depth(), *r, kAll[i], options);
    if (v.ok()) {
      out[i] = *v;
    } else {
      out[i] = SharpnessValue{std::numeric_limits<double>::quiet_NaN(),
                              std::numeric_limits<double>::quiet_NaN(), *r};
    }
  }
  return out;
}

Result<double> EstimateNoiseLevel(const cv::Mat& image, const cv::Rect& roi,
                                  const NoiseEstimateOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("noise options: " + why);
  const int n = options.patch_px;
  auto r = internal::CheckImageAndRoi(image, roi, n + 2);
  if (!r.ok()) return r.status();
  cv::Mat f;
  image(*r).convertTo(f, CV_32F);
  const int d = n * n;
  // Patches (flat, row-major) and their texture strength ξ = Σ (Dh p)² + (Dv p)².
  std::vector<float> patches;
  std::vector<double> strength;
  for (int y = 0; y + n <= f.rows; y += options.stride_px) {
    for (int x = 0; x + n <= f.cols; x += options.stride_px) {
      double xi = 0;
      for (int j = 0; j < n; ++j) {
        const float* row = f.ptr<float>(y + j);
        const float* next = j + 1 < n ? f.ptr<float>(y + j + 1) : nullptr;
        for (int i = 0; i < n; ++i) {
          patches.push_back(row[x + i]);
          if (i + 1 < n) xi += std::pow(row[x + i + 1] - row[x + i], 2);
          if (next) xi += std::pow(next[x + i] - row[x + i], 2);
        }
      }
      strength.push_back(xi);
    }
  }
  if (strength.size() < static_cast<size_t>(2 * d)) {
    return InvalidInput("image too small for the noise estimate (" +
                        std::to_string(strength.size()) + " patches)");
  }
  auto min_eigen_variance = [&](const std::vector<int>& idx) {
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(d);
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(d, d);
    for (int i : idx) {
      const Eigen::Map<const Eigen::VectorXf> p(patches.data() + static_cast<size_t>(i) * d, d);
      const Eigen::VectorXd pd = p.cast<double>();
      mean += pd;
      cov.selfadjointView<Eigen::Lower>().rankUpdate(pd);
    }
    const double m = static_cast<double>(idx.size());
    mean /= m;
    cov = cov.selfadjointView<Eigen::Lower>();
    cov = (cov - m * mean * mean.transpose()) / (m - 1);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov, Eigen::EigenvaluesOnly);
    // The smallest sample eigenvalue of M noise-only patches sits near the
    // Marchenko–Pastur lower edge σ²(1 − sqrt(d/M))²: undo that bias.
    const double edge = std::pow(1.0 - std::sqrt(static_cast<double>(d) / m), 2);
    return std::max(0.0, es.eigenvalues()[0]) / std::max(edge, 0.05);
  };
  // Start from the weakest-texture fraction, then iterate Liu et al.'s
  // threshold: for white noise σ², ξ ≈ Gamma(k = n²/2, θ = 2·E[ξ]/n²) with
  // E[ξ] = 4 n (n − 1) σ²; keep patches below its 99th percentile
  // (Wilson–Hilferty approximation of the Gamma quantile).
  std::vector<int> order(strength.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return strength[a] < strength[b]; });
  const size_t keep = std::max<size_t>(d + 1, static_cast<size_t>(options.weak_fraction * order.size()));
  std::vector<int> selected(order.begin(), order.begin() + std::min(keep, order.size()));
  double variance = min_eigen_variance(selected);
  const double k = d / 2.0;
  const double z99 = 2.3263;
  const double wh = std::pow(1.0 - 1.0 / (9.0 * k) + z99 * std::sqrt(1.0 / (9.0 * k)), 3);
  for (int it = 0; it < options.iterations; ++it) {
    const double tau = variance * 4.0 * n * (n - 1) * wh;
    std::vector<int> next;
    for (int i : order) {
      if (strength[i] < tau) next.push_back(i);
    }
    if (next.size() < static_cast<size_t>(d + 1)) break;
    const double v = min_eigen_variance(next);
    selected.swap(next);
    if (std::abs(v - variance) <= 1e-6 * std::max(1.0, variance)) {
      variance = v;
      break;
    }
    variance = v;
  }
  return std::sqrt(variance);
}

}  // namespace semvs::dfd
