#pragma once
// Fourier blur estimate between an in-focus reference I* and a current image I
// (thesis §4.3.1, eq. 4.43–4.46 as corrected in ERRATA.md, with the noise
// handling of §4.3.3).
//
// With I = I* ∗ f and f Gaussian (eq. 4.17), |I_f| = |I*_f| e^{−2π²ρ²σ²} with ρ
// in cycles per pixel (eq. 4.44), so for each frequency bin
//   σ² = (ln|I*_f| − ln|I_f|) / (2π²ρ²)                     (eq. 4.46)
// σ² is averaged over a low-frequency confidence region R_c = {ρ_min ≤ ρ ≤ ρ_max}
// that skips DC, weighted by (2π²ρ²)²·|I*_f|² (the least-squares slope of the
// log-ratio against 2π²ρ², which down-weights the noisiest bins).
// Noise (§4.3.3): additive white noise of level σn adds N = n·σn² to every bin's
// expected power, which biases σ towards 0 or negative values near focus.
// Modelled here by subtracting N from both power spectra (bins where either
// power drops below `min_snr`·N are dropped) and, as the thesis does, by an
// empirical bias e measured on several images taken at the reference depth
// (σ = σ̂ − e, `CalibrateNoiseBias`).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"
#include "semvs/dfd/sharpness.h"

namespace semvs::dfd {

struct FourierBlurOptions {
  double min_radius_cpp = 0.0;     // inner radius of R_c (cycles/pixel); 0: 2 bins (skips DC and window leakage)
  double max_radius_cpp = 0.12;    // outer radius of R_c (cycles/pixel)
  bool hann_window = true;         // apodise the ROI before the DFT
  bool subtract_noise_power = true;
  double noise_level = -1;         // σn in grey levels; < 0: estimated from each image
  double min_snr = 2.0;            // a bin's power must exceed min_snr·N in both images
  double bias_sigma_px = 0;        // e of §4.3.3 (from CalibrateNoiseBias)
  int min_bins = 8;                // fewer usable bins → Refused
  PreFilterOptions prefilter;

  bool IsValid(std::string* why) const;
};

struct BlurEstimate {
  double sigma_px = 0;        // max(0, σ̂ − e): the blur relative to the reference
  double sigma_raw_px = 0;    // σ̂ = sign(σ²)·sqrt(|σ²|) before the bias correction
  double sigma_sq_px2 = 0;    // weighted mean σ² over R_c (signed: < 0 means sharper than I*)
  double sigma_sq_std_px2 = 0;  // weighted spread of the per-bin σ² (confidence of the estimate)
  int bins_used = 0;
  double noise_level = 0;     // σn used for the power subtraction
};

// The reference side, computed once (spectrum magnitudes of I*(roi)).
// Immutable after Create; cheap to copy (shares the spectrum).
class FourierReference {
 public:
  // InvalidInput on bad image/ROI; Refused for a texture-less reference.
  static Result<FourierReference> Create(const cv::Mat& reference, const cv::Rect& roi,
                                         const FourierBlurOptions& options = {});
  const cv::Rect& roi() const { return roi_; }
  const FourierBlurOptions& options() const { return options_; }
  double noise_level() const { return noise_level_; }

 private:
  friend Result<BlurEstimate> EstimateBlur(const FourierReference&, const cv::Mat&);
  friend Result<BlurEstimate> EstimateBlurWithBias(const FourierReference&, const cv::Mat&, double);
  cv::Rect roi_;
  FourierBlurOptions options_;
  double noise_level_ = 0;
  cv::Mat window_;               // CV_32F Hann window (or empty)
  int u_max_ = 0;                // highest horizontal frequency index in R_c
  std::vector<int> bin_index_;   // indices of R_c bins in the low spectrum (u·H + v)
  std::vector<float> rho_sq_;    // ρ² of those bins (cycles²/px²)
  std::vector<float> ref_power_; // |I*_f|² of those bins
};

// σ of the current image relative to the reference, on the reference's ROI.
// Refused when fewer than options.min_bins bins are usable.
Result<BlurEstimate> EstimateBlur(const FourierReference& reference, const cv::Mat& current);
// Same with an explicit bias e overriding options.bias_sigma_px.
Result<BlurEstimate> EstimateBlurWithBias(const FourierReference& reference,
                                          const cv::Mat& current, double bias_sigma_px);

// §4.3.3: the bias e = mean σ̂ of images taken at the reference's own depth
// (the true σ there is 0). Needs at least 2 images.
Result<double> CalibrateNoiseBias(const FourierReference& reference,
                                  const std::vector<cv::Mat>& same_depth_images);

}  // namespace semvs::dfd
