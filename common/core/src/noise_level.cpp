#include "semvs/common/noise_level.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

namespace semvs {
namespace {

// Effective degrees of freedom per residual pixel of the Laplacian-difference
// operator on white noise: 1 / Σ_lags ρ², ρ1 = (1, −2/3, 1/6) per axis.
constexpr double kLagCorrelationSum = (1.0 + 2.0 * 4.0 / 9.0 + 2.0 / 36.0) * (1.0 + 2.0 * 4.0 / 9.0 + 2.0 / 36.0);

// Φ⁻¹(p) of the standard normal by bisection on erfc (p in (0, 1)).
double NormalQuantile(double p) {
  double lo = -10, hi = 10;
  for (int i = 0; i < 80; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// q-quantile of χ²_k / k (Wilson–Hilferty).
double ChiSquareOverKQuantile(double k, double q) {
  const double a = 2.0 / (9.0 * k);
  return std::pow(std::max(1e-6, 1.0 - a + NormalQuantile(q) * std::sqrt(a)), 3);
}

// P(χ²_k / k ≤ x) (Wilson–Hilferty).
double ChiSquareOverKCdf(double k, double x) {
  const double a = 2.0 / (9.0 * k);
  return 0.5 * std::erfc(-((std::cbrt(std::max(0.0, x)) - (1.0 - a)) / std::sqrt(a)) / std::sqrt(2.0));
}

// E[X | X ≤ c] for X ~ χ²_k / k: x·f_k(x) = f_{k+2}(x·k/(k+2))·… gives
// E[X·1{X ≤ c}] = P(χ²_{k+2} ≤ k c), so the ratio F_{k+2}(k c) / F_k(k c).
double TruncatedChiSquareOverKMean(double k, double c) {
  return ChiSquareOverKCdf(k + 2, c * k / (k + 2)) / ChiSquareOverKCdf(k, c);
}

struct BlockStats {
  std::vector<double> energy;  // mean r² of the unsaturated blocks
  int total = 0;
};

// Per-block mean of r² over block × block residual pixels (residual pixel
// (i, j) is centred on image pixel (i + 1, j + 1)).
BlockStats BlockEnergies(const cv::Mat& f, const cv::Mat& saturated, int block,
                         double max_saturated_fraction) {
  const int bx = (f.cols - 2) / block, by = (f.rows - 2) / block;
  BlockStats out;
  out.total = bx * by;
  out.energy.reserve(out.total);
  for (int b = 0; b < by; ++b) {
    for (int a = 0; a < bx; ++a) {
      double sum = 0;
      int clipped = 0;
      for (int j = 0; j < block; ++j) {
        const int y = 1 + b * block + j;
        const float* up = f.ptr<float>(y - 1);
        const float* row = f.ptr<float>(y);
        const float* down = f.ptr<float>(y + 1);
        const uint8_t* sat = saturated.empty() ? nullptr : saturated.ptr<uint8_t>(y);
        for (int i = 0; i < block; ++i) {
          const int x = 1 + a * block + i;
          const double r = (up[x - 1] + up[x + 1] + down[x - 1] + down[x + 1]) -
                           2.0 * (up[x] + down[x] + row[x - 1] + row[x + 1]) + 4.0 * row[x];
          sum += r * r;
          if (sat && sat[x]) ++clipped;
        }
      }
      if (clipped > max_saturated_fraction * block * block) continue;
      out.energy.push_back(sum / (block * block));
    }
  }
  return out;
}

// Pixels at the integer type's limits (empty for float images).
cv::Mat SaturationMask(const cv::Mat& image) {
  if (image.depth() != CV_8U && image.depth() != CV_16U) return {};
  const double top = image.depth() == CV_8U ? 255.0 : 65535.0;
  cv::Mat low = image == 0, high = image == top;
  return low | high;
}

}  // namespace

bool RobustNoiseOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (block_px < 4 || block_px > 256) return fail("block_px must be in [4, 256]");
  if (!(quantile > 0 && quantile <= 0.5)) return fail("quantile must be in (0, 0.5]");
  if (!(max_saturated_fraction >= 0 && max_saturated_fraction <= 1))
    return fail("max_saturated_fraction must be in [0, 1]");
  if (min_blocks < 1) return fail("min_blocks must be >= 1");
  if (refine_iterations < 0 || refine_iterations > 20) return fail("refine_iterations must be in [0, 20]");
  return true;
}

Result<RobustNoiseEstimate> EstimateNoiseLevelRobust(const cv::Mat& image, const RobustNoiseOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("noise options: " + why);
  if (image.empty()) return InvalidInput("noise level: empty image");
  if (image.channels() != 1 || image.dims != 2) return InvalidInput("noise level: image must be one-channel 2-D");
  const int d = image.depth();
  if (d != CV_8U && d != CV_16U && d != CV_32F) return InvalidInput("noise level: image must be mono8, mono16 or CV_32F");
  // Shrink the block until min_blocks fit (never below 4 × 4).
  int block = options.block_px;
  const int w = image.cols - 2, h = image.rows - 2;
  while (block > 4 && (w / block) * (h / block) < options.min_blocks) --block;
  if (w < 4 || h < 4 || (w / block) * (h / block) < options.min_blocks) {
    std::ostringstream oss;
    oss << "noise level: a " << image.cols << "x" << image.rows << " image holds fewer than " << options.min_blocks
        << " blocks of 4x4 pixels";
    return InvalidInput(oss.str());
  }
  cv::Mat f;
  image.convertTo(f, CV_32F);
  BlockStats stats = BlockEnergies(f, SaturationMask(image), block, options.max_saturated_fraction);
  if (static_cast<int>(stats.energy.size()) < options.min_blocks) {
    std::ostringstream oss;
    oss << "noise level: only " << stats.energy.size() << " of " << stats.total
        << " blocks are unsaturated (need " << options.min_blocks << ")";
    return InvalidInput(oss.str());
  }
  const size_t n = stats.energy.size();
  const size_t rank = std::min(n - 1, static_cast<size_t>(std::floor(options.quantile * (n - 1) + 0.5)));
  std::nth_element(stats.energy.begin(), stats.energy.begin() + rank, stats.energy.end());
  const double v_q = stats.energy[rank];
  const double k = block * block / kLagCorrelationSum;
  // The rank's own probability ((rank + 0.5) / n) matches the order statistic
  // better than q for few blocks.
  const double p = (static_cast<double>(rank) + 0.5) / static_cast<double>(n);
  double var36 = std::max(0.0, v_q) / ChiSquareOverKQuantile(k, p);  // 36 σn²
  // Refine: the mean over every block consistent with noise alone (v_b below
  // the 99th percentile of 36 σn² χ²_k/k), corrected for that truncation. On a
  // noise-dominated image this is the whole-image mean (precise); textured
  // blocks stay out.
  const double c99 = ChiSquareOverKQuantile(k, 0.99);
  const double truncated_mean = TruncatedChiSquareOverKMean(k, c99);
  for (int it = 0; it < options.refine_iterations && var36 > 0; ++it) {
    double sum = 0;
    int count = 0;
    for (double v : stats.energy) {
      if (v <= var36 * c99) {
        sum += v;
        ++count;
      }
    }
    if (count == 0) break;
    var36 = sum / count / truncated_mean;
  }
  RobustNoiseEstimate out;
  out.sigma = std::sqrt(var36 / 36.0);
  out.block_px = block;
  out.blocks_used = static_cast<int>(n);
  out.blocks_total = stats.total;
  return out;
}

double RobustNoiseSigma(const cv::Mat& image, const RobustNoiseOptions& options) {
  auto r = EstimateNoiseLevelRobust(image, options);
  if (r.ok()) return r->sigma;
  // Small images: as many blocks as fit, down to one (the whole interior).
  RobustNoiseOptions small = options;
  small.min_blocks = 1;
  r = EstimateNoiseLevelRobust(image, small);
  return r.ok() ? r->sigma : 0.0;
}

}  // namespace semvs
