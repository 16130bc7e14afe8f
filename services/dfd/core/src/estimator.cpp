#include "semvs/dfd/estimator.h"

#include <cmath>

namespace semvs::dfd {

bool EstimatorOptions::IsValid(std::string* why) const {
  if (!sharpness.IsValid(why) || !gradient.IsValid(why) || !fourier.IsValid(why) ||
      !particle_filter.IsValid(why))
    return false;
  if (!(aperture_radius_um > 0) || !(probe_sigma_um >= 0) || !(default_dt_s > 0)) {
    if (why) *why = "aperture_radius_um and default_dt_s must be > 0, probe_sigma_um >= 0";
    return false;
  }
  return true;
}

EstimatorOutput EstimateFrame(const Frame& frame, const EstimatorState& state,
                              const EstimatorOptions& options) {
  EstimatorOutput out;
  out.next = state;
  FrameEstimate& e = out.estimate;
  e.frame_seq = frame.seq;
  e.function = std::string(ToString(options.function));
  std::string why;
  if (!options.IsValid(&why)) {
    out.status = InvalidInput("estimator options: " + why);
    return out;
  }
  auto sharp = Sharpness(frame.image, options.roi, options.function, options.sharpness);
  if (!sharp.ok()) {
    out.status = sharp.status();
    return out;
  }
  e.sharpness = *sharp;
  auto grad = ComputeGradientFeature(frame.image, options.roi, options.gradient);
  if (!grad.ok()) {
    out.status = grad.status();
    return out;
  }
  e.gradient = *grad;
  e.noise_level = grad->noise_level;
  if (state.reference) {
    auto blur = EstimateBlur(*state.reference, frame.image);
    if (blur.ok()) e.blur = *blur;
  }
  const double g = grad->g_per_pixel;
  if (state.model) {
    if (e.blur) {
      auto d = DepthFromSigma(*state.model, e.blur->sigma_px);
      if (d.ok()) e.depth_from_sigma = *d;
    }
    auto d = DepthFromGradient(*state.model, g);
    if (d.ok()) e.depth_from_gradient = *d;
    if (options.use_particle_filter && state.filter) {
      double dt = frame.stamp_s - state.last_stamp_s;
      if (!(dt > 0) || state.filter->steps == 0) dt = options.default_dt_s;
      ParticleFilterOptions po = options.particle_filter;
      po.z_min_um = state.model->z_min_um;
      po.z_max_um = state.model->z_max_um;
      po.tau = 1.0 / (2.0 * std::pow(std::max(state.model->g_residual_std, 1e-9 * std::abs(g) + 1e-12), 2));
      const DepthModel& model = *state.model;
      auto next = ParticleFilterStep(*state.filter, g, dt,
                                     [&model](double z) { return model.PredictG(z); }, po);
      if (next.ok()) {
        e.depth_filtered = EstimateState(*next);
        out.next.filter = std::move(next).value();
      }
    }
  }
  out.next.last_stamp_s = frame.stamp_s;
  // Analytic Jacobian (eq. 4.24/4.25): ∂G/∂(σ²)·∂(σ²)/∂Z.
  if (frame.pixel_size_um > 0 && frame.working_distance_mm > 0) {
    const bool below = options.side == DefocusSide::kBelowFocus;
    const BlurModel optics = BlurModel::FromOptics(options.aperture_radius_um,
                                                   frame.working_distance_mm,
                                                   1.0 / frame.pixel_size_um,
                                                   options.probe_sigma_um, 0.0);
    const double k = below ? -optics.slope_px_per_um : optics.slope_px_per_um;  // ∂σ/∂Z
    const double per_px = 1.0 / grad->pixel_count;
    if (e.blur) {
      e.dg_dz_per_um = per_px * AnalyticJacobianFromSigma(*grad, e.blur->sigma_px, k);
      e.jacobian_valid = true;
    } else if (state.model && (e.depth_filtered || e.depth_from_gradient)) {
      const double z = e.depth_filtered ? e.depth_filtered->z_um : e.depth_from_gradient->z_um;
      BlurModel m = optics;
      m.focus_z_um = state.model->best_focus_z_um;
      e.dg_dz_per_um = per_px * AnalyticJacobian(*grad, m, z);
      e.jacobian_valid = true;
    }
  }
  return out;
}

Result<EstimatorState> SetReference(const Frame& reference, const EstimatorState& state,
                                    const EstimatorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("estimator options: " + why);
  auto ref = FourierReference::Create(reference.image, options.roi, options.fourier);
  if (!ref.ok()) return ref.status();
  EstimatorState next = state;
  next.reference = *ref;
  return next;
}

Result<EstimatorState> SetModel(const DepthModel& model, const EstimatorState& state,
                                const EstimatorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("estimator options: " + why);
  if (!(model.z_max_um > model.z_min_um)) return InvalidInput("depth model: empty trained range");
  EstimatorState next = state;
  next.model = model;
  ParticleFilterOptions po = options.particle_filter;
  po.init_z_min_um = po.z_min_um = model.z_min_um;
  po.init_z_max_um = po.z_max_um = model.z_max_um;
  po.tau = 1.0 / (2.0 * std::pow(std::max(model.g_residual_std, 1e-12), 2));
  auto pf = InitParticleFilter(po);
  if (!pf.ok()) return pf.status();
  next.filter = std::move(pf).value();
  return next;
}

}  // namespace semvs::dfd
