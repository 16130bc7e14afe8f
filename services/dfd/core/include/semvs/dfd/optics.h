#pragma once
// The column's optics learned from a focus sweep the system drives itself
// (stage z in the dfd training sweep, or the working distance in autofocus),
// instead of being given the scenario's aperture (issue 15, item 2).
//
// Model (PHYSICS.md, the defocus cone): a point at defocus Δ = z − z0 is blurred
// by σ² = σ0² + (k Δ)², k = α p / 2 px per µm (α = R_a / W the beam half-angle,
// p pixels per µm on the sample). The Fourier blur against any reference frame
// of the sweep measures σ² − σ_ref² (fourier_blur.h), so
//   σ²_rel(z) = c0 + c1 z + c2 z²,   k = sqrt(c2),   z0 = −c1 / (2 c2).
// From k: the depth of field D = 2 / (p α) = 1 / k (eq. 1.2), and the
// aperture radius R_a = α W = 2 k W / p. The G peak of the sweep is located
// independently (parabola through the sharpest sample and its neighbours);
// its offset from z0 is the "G-peak offset" (a focus measure biased by
// relief or noise peaks away from the blur minimum).
//
// Uncertainties: the least-squares covariance of (c0, c1, c2) scaled by the
// residual variance, propagated to k, z0, D and R_a to first order; the G peak
// carries the sweep's quantisation step / sqrt(12) at least.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"
#include "semvs/dfd/depth.h"
#include "semvs/dfd/fourier_blur.h"
#include "semvs/dfd/gradient.h"

namespace semvs::dfd {

struct OpticsSample {
  double z_um = 0;            // sweep axis (stage z or working distance), µm
  double g = 0;               // a focus measure (higher is sharper), any unit
  bool sigma_valid = false;
  double sigma_sq_px2 = 0;    // signed Fourier σ² against the sweep's reference (BlurEstimate)
};

struct OpticsLearningOptions {
  // Samples closer than this many (learned) depths of field to z0 are left out
  // of the σ² fit: the Fourier σ is noise-biased near focus (§4.3.3).
  double exclusion_dof = 1.0;
  // Samples blurred beyond this are left out: the confidence region's bins
  // fall under the noise floor and the estimate saturates.
  double max_sigma_px = 6.0;
  int min_samples = 6;        // in the final fit (both sides of focus together)
  int iterations = 3;         // exclusion refits
  // The sweep carries focus information when its G curve has a peak: the
  // sharpest frame's G above this multiple of the most blurred frame's
  // (white noise alone gives a flat curve; a weak texture over the noise
  // floor still gives a peak — the single-frame texture test of
  // GradientOptions refuses a low-texture membrane whose curve is 1.6x).
  double min_peak_contrast = 1.2;
  bool IsValid(std::string* why) const;
};

struct LearnedOptics {
  double slope_px_per_um = 0;         // k = ∂σ/∂|Δ| (px of blur per µm of defocus)
  double slope_std_px_per_um = 0;
  double focus_z_um = 0;              // z0, σ minimum, on the sweep axis
  double focus_z_std_um = 0;
  double g_peak_z_um = 0;             // the focus measure's peak on the sweep axis
  double g_peak_offset_um = 0;        // g_peak_z − z0
  double g_peak_offset_std_um = 0;
  double depth_of_field_um = 0;       // D = 1 / k
  double depth_of_field_std_um = 0;
  double aperture_radius_um = 0;      // R_a = 2 k W / p
  double aperture_radius_std_um = 0;
  double working_distance_mm = 0;     // W and pixel size of the sweep's frames
  double pixel_size_um = 0;
  int samples_used = 0;
  double sigma_sq_residual_px2 = 0;   // rms residual of the σ² fit

  // Side of focus of a position on the sweep axis (kBelowFocus: z < z0), and
  // how many standard deviations of z0 separate it from the focus.
  DefocusSide SideOf(double z_um) const {
    return z_um < focus_z_um ? DefocusSide::kBelowFocus : DefocusSide::kAboveFocus;
  }
  double SideSignificance(double z_um) const;
  // Depth of field at another column setting: D scales as W (α = R_a / W) and
  // as the pixel size (eq. 1.2: D = 2 s W / R_a).
  double DepthOfFieldUmAt(double working_distance_mm, double pixel_size_um) const;
};

// Fits the model to samples. InvalidInput on bad options/samples; Refused when
// fewer than min_samples remain or the fit has no curvature (c2 ≤ 0).
Result<LearnedOptics> LearnOptics(const std::vector<OpticsSample>& samples, double working_distance_mm,
                                  double pixel_size_um, const OpticsLearningOptions& options = {});

struct SweepImage {
  double z_um = 0;
  cv::Mat image;                      // CV_8UC1 or CV_16UC1, same size along the sweep
};

// The Gaussian blur s (px) that best turns `reference` into `current` under
// an affine grey-level map (least squares on the interior, golden-section
// search of s in [0, max_sigma_px]): σ_rel of a frame blurred more than the
// reference. Direct image-domain matching: unlike the Fourier ratio of
// fourier_blur.h it is not biased by spectral leakage of a relief or noise
// floor (measured on the simulator: the Fourier σ² reads ~12 % low at 1000x).
Result<double> MatchBlurSigmaPx(const cv::Mat& reference, const cv::Mat& current, double max_sigma_px);

// From raw frames: G per pixel on each (`gradient`), the sharpest frame as the
// reference, σ² of every frame against it by MatchBlurSigmaPx, then LearnOptics.
Result<LearnedOptics> LearnOpticsFromSweep(const std::vector<SweepImage>& sweep, double working_distance_mm,
                                           double pixel_size_um, const OpticsLearningOptions& options = {},
                                           const GradientOptions& gradient = {});

}  // namespace semvs::dfd
