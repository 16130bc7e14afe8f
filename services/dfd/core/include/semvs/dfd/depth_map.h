#pragma once
// Per-pixel shape from focus over a focus sweep (thesis §4.1.1, "depth from
// focus"; the defocus model of PHYSICS.md): frames of one view taken at known
// offsets along the optical axis (stage z or working distance), a windowed
// focus measure per pixel built from the sharpness functions of sharpness.h,
// the peak of each pixel's focus curve refined by a least-squares Gaussian
// (or parabola) fit around its maximum, a per-pixel confidence, and pixels
// without focus information masked (NaN in the map, 0 in the mask), never
// filled in. DDS-free and pure.
//
// Units and signs: offsets `z_um` are along the stage's +z (towards the
// column; for a working-distance sweep pass z_um = −ΔWD in µm, the same
// direction). A pixel whose surface point comes into focus at offset z_peak
// lies at height h = best_focus_z_um − z_peak (µm, + towards the column)
// relative to the sweep's best focus (the peak of the whole-frame focus
// measure). Its camera depth at offset 0 is Z_c = W + z_peak (W: the working
// distance of the sweep).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"
#include "semvs/dfd/sharpness.h"

namespace semvs::dfd {

// How the peak of a pixel's focus curve is refined.
enum class PeakFit {
  kGaussian,   // parabola through log F (a Gaussian focus curve), least squares
  kParabolic,  // parabola through F, least squares
};
std::string_view ToString(PeakFit f);
Result<PeakFit> ParsePeakFit(std::string_view name);  // "gaussian", "parabolic"

struct DepthMapOptions {
  // Local focus measure: the sum of the function's per-pixel terms over a
  // window_px × window_px window (the function evaluated on that window, the
  // neighbour terms of its border pixels included), per pixel. Supported:
  // tenengrad, squared_gradient, brenner, threshold_absolute_gradient,
  // normalized_variance (the others are not sums of local terms).
  SharpnessFunction function = SharpnessFunction::kTenengrad;
  SharpnessOptions sharpness;      // θ and the pre-filter (applied to each whole frame)
  int window_px = 41;              // odd, ≥ 3
  PeakFit fit = PeakFit::kGaussian;
  int fit_half_width_frames = 10;  // frames each side of the maximum in the fit (1..20)
  // A pixel is kept when the prominence of its focus curve (max − min) is at
  // least min_snr times the curve's frame-to-frame noise (robust, from second
  // differences); below that the view has no focus information there.
  double min_snr = 16.0;
  int min_frames = 5;

  bool IsValid(std::string* why) const;
};

// One frame of the sweep: the image (single channel, all the same size) and
// its offset along +z (µm) from the sweep's start pose.
struct FocusSweepFrame {
  double z_um = 0;
  cv::Mat image;
};

struct DepthMap {
  cv::Mat height_um;     // CV_32F, frame size: h relative to best focus; NaN where masked
  cv::Mat confidence;    // CV_32F in [0, 1): 1 − min_snr / snr, 0 where masked
  cv::Mat mask;          // CV_8U: 255 valid, 0 masked
  cv::Mat peak_z_um;     // CV_32F: z_peak per pixel (NaN where masked)
  double best_focus_z_um = 0;  // peak of the whole-frame focus measure
  double coverage = 0;         // fraction of valid pixels
  int frames = 0;
  int masked_no_texture = 0;   // pixels below min_snr
  int masked_unbracketed = 0;  // maximum at the first/last frame or a fit outside the fitted frames
};

// The windowed focus measure of one frame (CV_32F, frame size, per pixel of
// the window). InvalidInput on a bad image or options.
Result<cv::Mat> LocalFocusMeasure(const cv::Mat& image, const DepthMapOptions& options);

// The map from a sweep. InvalidInput on bad options, mixed frame sizes,
// non-finite or repeated z, fewer than min_frames frames or z not strictly
// increasing; Refused when the whole-frame focus curve has no focus
// information (prominence below min_snr × its noise) or no bracketed peak
// (the sweep does not straddle the focus).
Result<DepthMap> EstimateDepthMap(const std::vector<FocusSweepFrame>& sweep, const DepthMapOptions& options);

}  // namespace semvs::dfd
