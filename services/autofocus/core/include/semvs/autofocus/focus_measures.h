#pragma once
// Image measures the autofocus needs from one frame: the image gradient G
// (thesis eq. 6.3), the ingredients of its analytic Jacobian (eq. 4.26–4.30,
// 6.5), a noise estimate and the scene checks (texture, saturation).
//
// All measures are per pixel of the region of interest, in grey levels of the
// input image (CV_8UC1 or CV_16UC1), after a Gaussian pre-filter (the thesis
// filters with a 5x5 Gaussian before autofocus, §6.4.3).
//
// Jacobian: for a Gaussian PSF f_σ (eq. 6.2) the blurred image I = I* * f_σ
// obeys the heat equation ∂I/∂σ = σ ΔI, so eq. 4.26–4.30 reduce to
//   ∂G/∂σ = 2 Σ ∇I · ∂∇I/∂σ = 2σ Σ ∇I · ∇(ΔI) = −2σ Σ (ΔI)²
// (integration by parts, boundary terms dropped). The current blur σ is not
// known; for edge-dominated samples (power spectrum ∝ 1/f²) G ∝ 1/σ² (the
// rational law of eq. 4.40), which gives σ̂² = G / Σ(ΔI)². Both sums are
// corrected for the contribution of white detector noise, whose variance is
// estimated from the frame itself (semvs/common/noise_level.h: robust to texture).
#include <opencv2/core.hpp>

#include <string>

#include "semvs/common/status.h"

namespace semvs::autofocus {

struct MeasureOptions {
  double prefilter_sigma_px = 1.0;   // Gaussian pre-filter; 0 disables it
  double texture_sigma_px = 3.0;     // smoothing for the texture (contrast) check
  bool IsValid(std::string* why) const;
};

struct FocusMeasures {
  double g_per_px = 0;              // eq. 6.3 on the pre-filtered ROI (central differences)
  double laplacian_per_px = 0;      // Σ (ΔI)² / N, 5-point Laplacian
  double noise_std = 0;             // white-noise σ of the raw ROI, grey levels
  double g_signal_per_px = 0;       // g minus the expected noise contribution (≥ 0)
  double laplacian_signal_per_px = 0;
  double sigma_px = 0;              // σ̂ = sqrt(G_s / L_s); 0 when there is no signal
  double dg_dsigma_per_px = 0;      // ∂G/∂σ = −2 σ̂ L_s (per pixel per pixel of blur)
  double mean = 0;                  // mean grey level of the raw ROI
  double texture_std = 0;           // std of the strongly smoothed ROI (noise mostly removed)
  double saturated_fraction = 0;    // pixels at the top or bottom of the grey range
  double full_scale = 255;          // 255 for 8-bit, 65535 for 16-bit
};

// Measures one frame. The ROI must lie inside the image and be at least 8x8
// pixels; an empty ROI means the whole image. The meter precomputes the noise
// gains of its filters (no per-frame kernel work).
class FocusMeter {
 public:
  static Result<FocusMeter> Create(const MeasureOptions& options);
  Result<FocusMeasures> Measure(const cv::Mat& image, const cv::Rect& roi) const;
  const MeasureOptions& options() const { return options_; }
  // Σ of squared filter taps: G_noise = noise_var * gradient_noise_gain, same for L.
  double gradient_noise_gain() const { return gradient_noise_gain_; }
  double laplacian_noise_gain() const { return laplacian_noise_gain_; }

 private:
  explicit FocusMeter(const MeasureOptions& options);
  MeasureOptions options_;
  double gradient_noise_gain_ = 0;
  double laplacian_noise_gain_ = 0;
};

}  // namespace semvs::autofocus
