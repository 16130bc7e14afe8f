#pragma once
// Sharpness functions of thesis §4.1.2 on a region of interest, the optional
// denoising pre-filters of §5.3.2 (Table 5.2) and a single-image noise-level
// estimate. DDS-free; every function is pure (no hidden state).
//
// Conventions: images are CV_8UC1 or CV_16UC1 (any single-channel type that
// converts to float works); an empty ROI means the whole image; values are
// computed in grey levels of the input type, sums over the ROI. Neighbour
// terms (x+k, y) that fall outside the ROI are dropped, never read outside it.
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"

namespace semvs::dfd {

// The sharpness functions of §4.1.2 (equation numbers of the thesis; see
// shared/brief/ERRATA.md for 4.2-4.5, 4.9 and 4.11).
enum class SharpnessFunction {
  kThresholdAbsoluteGradient,  // eq. 4.3: Σ |I(x+1,y) − I(x,y)|, terms ≥ θ dropped
  kSquaredGradient,            // eq. 4.4: Σ (I(x+1,y) − I(x,y))², terms ≥ θ dropped
  kBrenner,                    // eq. 4.5: Σ (I(x+2,y) − I(x,y))², terms ≥ θ dropped
  kTenengrad,                  // eq. 4.6–4.7: Σ (Sx*I)² + (Sy*I)², Sobel — this is G
  kGaussianDerivative,         // eq. 4.8: Σ ((G*D)x*I)² + ((G*D)y*I)², derivative of Gaussian
  kNormalizedVariance,         // eq. 4.9 (ERRATA): (1/(MNμ)) Σ (I − μ)²
  kVollathF4,                  // eq. 4.10: Σ I(x,y)I(x+1,y) − Σ I(x,y)I(x+2,y)
  kVollathF5,                  // eq. 4.11 (ERRATA): Σ I(x,y)I(x+1,y) − MNμ²
  kRange,                      // eq. 4.12: max − min intensity with h(i) > 0
  kEntropy,                    // eq. 4.13: −Σ p_i log2 p_i over the grey-level histogram
};
inline constexpr int kNumSharpnessFunctions = 10;

// All functions, in the enum's order (for sweeps and the CLI).
const std::array<SharpnessFunction, kNumSharpnessFunctions>& AllSharpnessFunctions();
// Stable snake_case names: "threshold_absolute_gradient", "squared_gradient",
// "brenner", "tenengrad", "gaussian_derivative", "normalized_variance",
// "vollath_f4", "vollath_f5", "range", "entropy".
std::string_view ToString(SharpnessFunction f);
// Parses a name as printed by ToString; InvalidInput listing the valid names otherwise.
Result<SharpnessFunction> ParseSharpnessFunction(std::string_view name);

// Denoising applied to the ROI before a sharpness function (Table 5.2).
enum class PreFilter { kNone, kMedian3, kGaussian, kNonLocalMeans };
std::string_view ToString(PreFilter f);
Result<PreFilter> ParsePreFilter(std::string_view name);  // "none", "median3", "gaussian", "nlm"

struct PreFilterOptions {
  PreFilter filter = PreFilter::kNone;
  double gaussian_sigma_px = 1.0;  // kGaussian (kernel 2*ceil(3σ)+1)
  float nlm_h = 10.0f;             // kNonLocalMeans: cv::fastNlMeansDenoising strength
  int nlm_template_px = 7;         // odd
  int nlm_search_px = 21;          // odd

  bool IsValid(std::string* why) const;
};

struct SharpnessOptions {
  // θ of eq. 4.2–4.5, applied to each term |ΔI|^p (in grey levels^p);
  // +inf gives the plain forms (the usual ones).
  double threshold = std::numeric_limits<double>::infinity();
  // σ of the Gaussian in eq. 4.8 (pixels).
  double gaussian_derivative_sigma_px = 1.0;
  // Histogram bins for range/entropy on 16-bit images (8-bit uses 256 levels).
  int histogram_bins_16u = 4096;
  PreFilterOptions prefilter;

  bool IsValid(std::string* why) const;
};

struct SharpnessValue {
  double value = 0;            // the function on the ROI
  double value_per_pixel = 0;  // value / ROI pixel count (for range/entropy: = value)
  cv::Rect roi;                // the ROI actually used (clipped full image if empty)
};

// Applies the pre-filter to `image(roi)` and returns a CV_32F copy of the ROI.
// InvalidInput on an empty image, a multi-channel image or a ROI not inside it.
Result<cv::Mat> PrefilterRoi(const cv::Mat& image, const cv::Rect& roi,
                             const PreFilterOptions& options);

// Evaluates one sharpness function on image(roi) (after the pre-filter).
Result<SharpnessValue> Sharpness(const cv::Mat& image, const cv::Rect& roi,
                                 SharpnessFunction function,
                                 const SharpnessOptions& options = {});

// Evaluates all functions with one pre-filtering pass (focus curves, CLI).
Result<std::array<SharpnessValue, kNumSharpnessFunctions>> AllSharpness(
    const cv::Mat& image, const cv::Rect& roi, const SharpnessOptions& options = {});

// Single-image noise level (standard deviation of additive white noise, grey
// levels), after Liu, Tanaka & Okutomi 2013 (the method the thesis uses for
// Table 5.2): the noise variance is the smallest eigenvalue of the covariance
// of weak-texture patches (corrected for the finite-sample bias of that
// eigenvalue); weak-texture patches are those whose gradient energy is below
// the 99th percentile expected for noise alone, iterated to a fixed point.
struct NoiseEstimateOptions {
  int patch_px = 5;                 // square patch side
  int stride_px = 1;
  double weak_fraction = 1.0;       // fraction of patches (lowest texture) of the first pass
  int iterations = 4;

  bool IsValid(std::string* why) const;
};
Result<double> EstimateNoiseLevel(const cv::Mat& image, const cv::Rect& roi = {},
                                  const NoiseEstimateOptions& options = {});

}  // namespace semvs::dfd
