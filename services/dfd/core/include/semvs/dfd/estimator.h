#pragma once
// The per-frame estimator the dfd service wraps (and the supervisor or the
// tracker may call in-process): one pure step from a frame and an explicit
// state to every estimate of the issue — chosen sharpness, G and L_G, σ when a
// reference is set, depth (σ, G and particle filter) once trained.
#include <optional>
#include <string>

#include "semvs/common/frame.h"
#include "semvs/common/status.h"
#include "semvs/dfd/depth.h"
#include "semvs/dfd/fourier_blur.h"
#include "semvs/dfd/gradient.h"
#include "semvs/dfd/particle_filter.h"
#include "semvs/dfd/sharpness.h"

namespace semvs::dfd {

struct EstimatorOptions {
  SharpnessFunction function = SharpnessFunction::kTenengrad;
  cv::Rect roi;                      // empty: whole frame
  SharpnessOptions sharpness;
  GradientOptions gradient;
  FourierBlurOptions fourier;
  // Optics for the analytic Jacobian's ∂(σ²)/∂Z (PHYSICS.md): α = R_a / W,
  // p from the frame's pixel size.
  double aperture_radius_um = 90;
  double probe_sigma_um = 0;
  DefocusSide side = DefocusSide::kBelowFocus;  // one-sided assumption (§7.4.2)
  // Particle filter; SetModel overrides its init/limit ranges with the trained
  // range and τ with 1/(2 σ_ε²) from the training residual (eq. 7.38).
  ParticleFilterOptions particle_filter;
  bool use_particle_filter = true;
  double default_dt_s = 0.1;         // frame interval when stamps do not advance

  bool IsValid(std::string* why) const;
};

// Everything the estimator remembers between frames. Value type.
struct EstimatorState {
  std::optional<FourierReference> reference;
  std::optional<DepthModel> model;
  std::optional<ParticleFilterState> filter;
  double last_stamp_s = 0;
};

struct FrameEstimate {
  uint64_t frame_seq = 0;
  std::string function;
  SharpnessValue sharpness;
  GradientFeature gradient;
  // Analytic L_G (eq. 4.24) with ∂(σ²)/∂Z from the optics: 2σk (eq. 4.25) with
  // σ the Fourier blur when a reference is set, else from the trained depth.
  // G is per pixel here (and in the depth model): dg_dz is per pixel too.
  double dg_dz_per_um = 0;
  bool jacobian_valid = false;
  std::optional<BlurEstimate> blur;
  std::optional<DepthEstimate> depth_from_sigma;
  std::optional<DepthEstimate> depth_from_gradient;
  std::optional<DepthStateEstimate> depth_filtered;
  double noise_level = 0;
};

struct EstimatorOutput {
  Status status;                // Refused "no focus information ..." for texture-less frames
  FrameEstimate estimate;       // filled as far as the status allows
  EstimatorState next;
};

EstimatorOutput EstimateFrame(const Frame& frame, const EstimatorState& state,
                              const EstimatorOptions& options);

// Makes `reference` the in-focus reference of later frames (resets the filter).
Result<EstimatorState> SetReference(const Frame& reference, const EstimatorState& state,
                                    const EstimatorOptions& options);
// Installs a trained model and (re)initialises the particle filter around its range.
Result<EstimatorState> SetModel(const DepthModel& model, const EstimatorState& state,
                                const EstimatorOptions& options);

}  // namespace semvs::dfd
