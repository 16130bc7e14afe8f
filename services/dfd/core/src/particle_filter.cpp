#include "semvs/dfd/particle_filter.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace semvs::dfd {
namespace {

double Reflect(double z, double lo, double hi) {
  for (int i = 0; i < 4 && (z < lo || z > hi); ++i) {
    if (z < lo) z = 2 * lo - z;
    if (z > hi) z = 2 * hi - z;
  }
  return std::clamp(z, lo, hi);
}

}  // namespace

bool ParticleFilterOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (num_particles < 2 || num_particles > 1000000) return fail("num_particles must be in [2, 1e6]");
  if (!(beta_theta_per_s >= 0)) return fail("beta_theta_per_s must be >= 0");
  if (!(v_bar_um_s >= 0)) return fail("v_bar_um_s must be >= 0");
  if (!(init_z_max_um >= init_z_min_um)) return fail("init_z_max_um must be >= init_z_min_um");
  if (!(init_v_std_um_s >= 0)) return fail("init_v_std_um_s must be >= 0");
  if (!(z_max_um > z_min_um)) return fail("z_max_um must be > z_min_um");
  if (!(tau > 0) || !std::isfinite(tau)) return fail("tau must be > 0");
  if (!(ess_threshold_ratio >= 0 && ess_threshold_ratio <= 1)) return fail("ess_threshold_ratio must be in [0, 1]");
  return true;
}

Result<ParticleFilterState> InitParticleFilter(const ParticleFilterOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("particle filter options: " + why);
  ParticleFilterState s;
  s.rng.seed(options.seed);
  std::uniform_real_distribution<double> uz(options.init_z_min_um, options.init_z_max_um);
  std::normal_distribution<double> nv(0.0, 1.0);
  s.particles.resize(options.num_particles);
  for (auto& p : s.particles) {
    p.z_um = Reflect(uz(s.rng), options.z_min_um, options.z_max_um);
    p.v_um_s = options.init_v_std_um_s * nv(s.rng);
  }
  s.weights.assign(options.num_particles, 1.0 / options.num_particles);
  s.last_ess = options.num_particles;
  return s;
}

double EffectiveSampleSize(std::span<const double> weights) {
  double s2 = 0;
  for (double w : weights) s2 += w * w;
  return s2 > 0 ? 1.0 / s2 : 0.0;
}

std::vector<int> SystematicResample(std::span<const double> weights, double u0) {
  const int n = static_cast<int>(weights.size());
  std::vector<int> idx(n);
  double cumulative = weights.empty() ? 0 : weights[0];
  int j = 0;
  for (int i = 0; i < n; ++i) {
    const double r = (i + u0) / n;
    // First j with cumulative weight l_j ≥ r (Algorithm 2, ERRATA).
    while (cumulative < r && j < n - 1) {
      ++j;
      cumulative += weights[j];
    }
    idx[i] = j;
  }
  return idx;
}

Result<ParticleFilterState> ParticleFilterStep(const ParticleFilterState& state,
                                               double observation, double dt_s,
                                               const ObservationModel& h,
                                               const ParticleFilterOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("particle filter options: " + why);
  if (!(dt_s > 0) || !std::isfinite(dt_s)) return InvalidInput("particle filter: dt_s must be > 0");
  if (!std::isfinite(observation)) return InvalidInput("particle filter: non-finite observation");
  if (!h) return InvalidInput("particle filter: no observation model");
  if (state.particles.size() != state.weights.size() || state.particles.empty())
    return InvalidInput("particle filter: state is not initialised");
  ParticleFilterState s = state;
  const int n = static_cast<int>(s.particles.size());
  // eq. 7.32 with α = exp(−β_θ Δt) and velocity noise v̄ sqrt(1 − α²) (ERRATA).
  const double alpha = std::exp(-options.beta_theta_per_s * dt_s);
  const double noise = options.v_bar_um_s * std::sqrt(std::max(0.0, 1.0 - alpha * alpha));
  std::normal_distribution<double> nv(0.0, 1.0);
  std::vector<double> log_l(n);
  double max_log = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    Particle& p = s.particles[i];
    const double z = p.z_um + dt_s * p.v_um_s;
    p.v_um_s = alpha * p.v_um_s + noise * nv(s.rng);
    p.z_um = Reflect(z, options.z_min_um, options.z_max_um);
    const double e = observation - h(p.z_um);
    // eq. 7.37–7.38 in the log domain: ln ω = ln ω_{k−1} − τ ε.
    log_l[i] = std::log(std::max(s.weights[i], 1e-300)) - options.tau * e * e;
    if (!std::isfinite(log_l[i])) log_l[i] = -std::numeric_limits<double>::infinity();
    max_log = std::max(max_log, log_l[i]);
  }
  double sum = 0;
  if (std::isfinite(max_log)) {
    for (int i = 0; i < n; ++i) {
      s.weights[i] = std::exp(log_l[i] - max_log);
      sum += s.weights[i];
    }
  }
  if (!(sum > 0) || !std::isfinite(sum)) {
    s.weights.assign(n, 1.0 / n);
    ++s.resets;
  } else {
    for (double& w : s.weights) w /= sum;
  }
  s.last_ess = EffectiveSampleSize(s.weights);
  if (s.last_ess < options.ess_threshold_ratio * n) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const std::vector<int> idx = SystematicResample(s.weights, u(s.rng));
    std::vector<Particle> next(n);
    for (int i = 0; i < n; ++i) next[i] = s.particles[idx[i]];
    s.particles.swap(next);
    s.weights.assign(n, 1.0 / n);
    ++s.resamples;
  }
  ++s.steps;
  return s;
}

DepthStateEstimate EstimateState(const ParticleFilterState& state) {
  DepthStateEstimate e;
  double z2 = 0;
  for (size_t i = 0; i < state.particles.size(); ++i) {
    const double w = state.weights[i];
    e.z_um += w * state.particles[i].z_um;
    e.v_um_s += w * state.particles[i].v_um_s;
    z2 += w * state.particles[i].z_um * state.particles[i].z_um;
  }
  e.z_std_um = std::sqrt(std::max(0.0, z2 - e.z_um * e.z_um));
  return e;
}

}  // namespace semvs::dfd
