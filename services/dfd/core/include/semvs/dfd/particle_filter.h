#pragma once
// Particle filter on the depth state S = (Z, Ż) (thesis §7.4.3).
//   Dynamics (eq. 7.32, Langevin, ERRATA parameters):
//     Z_k = Z_{k−1} + Δt Ż_{k−1},   Ż_k = α Ż_{k−1} + v̄ sqrt(1 − α²) ν,
//     α = exp(−β_θ Δt), ν ~ N(0, 1).
//   Observation (eq. 7.33): O_k = H(Z_k) + ε, here H = the trained G(Z) model.
//   Likelihood (eq. 7.38): p(O|S) ∝ exp(−τ (O − H(S))²); weights (eq. 7.37)
//   ω ∝ ω_{k−1} p(O|S), normalised (Algorithm 1); estimate = Σ ω S (eq. 7.36).
//   Resampling (Algorithm 2 per ERRATA): systematic, when the effective sample
//   size 1/Σω² falls below `ess_threshold_ratio`·N; all weights then 1/N.
// The state carries its own random engine, so a step is a pure function of
// (state, observation): the same seed gives the same trajectory.
#include <cstdint>
#include <functional>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "semvs/common/status.h"

namespace semvs::dfd {

struct ParticleFilterOptions {
  int num_particles = 200;             // §7.5.2
  double beta_theta_per_s = 0.5;       // β_θ of α = exp(−β_θ Δt)
  double v_bar_um_s = 20.0;            // steady-state velocity spread v̄
  double init_z_min_um = -150, init_z_max_um = 0;  // uniform initial Z
  double init_v_std_um_s = 10.0;
  double z_min_um = -1e9, z_max_um = 1e9;          // particles are reflected into this range
  double tau = 1.0;                    // τ of eq. 7.38 (1/(2σ_ε²) for Gaussian ε)
  double ess_threshold_ratio = 0.5;
  uint64_t seed = 1;

  bool IsValid(std::string* why) const;
};

struct Particle {
  double z_um = 0;
  double v_um_s = 0;
};

struct ParticleFilterState {
  std::vector<Particle> particles;
  std::vector<double> weights;   // normalised, Σ = 1
  std::mt19937_64 rng;
  int steps = 0;
  int resamples = 0;
  int resets = 0;
  double last_ess = 0;           // ESS before the last resampling decision
};

struct DepthStateEstimate {
  double z_um = 0, v_um_s = 0;   // eq. 7.36
  double z_std_um = 0;
};

// Uniform initial particles, equal weights. InvalidInput on bad options.
Result<ParticleFilterState> InitParticleFilter(const ParticleFilterOptions& options);

// H(Z): predicted observation for a particle at depth Z.
using ObservationModel = std::function<double(double z_um)>;

// One frame (Algorithm 1): propagate with eq. 7.32 over dt_s, weight with the
// observation, normalise, resample if ESS is low. InvalidInput on dt_s ≤ 0 or
// non-finite observations. If every likelihood underflows, the weights are
// reset to uniform (counted in `resets`) instead of dividing by zero.
Result<ParticleFilterState> ParticleFilterStep(const ParticleFilterState& state,
                                               double observation, double dt_s,
                                               const ObservationModel& h,
                                               const ParticleFilterOptions& options);

DepthStateEstimate EstimateState(const ParticleFilterState& state);
double EffectiveSampleSize(std::span<const double> weights);
// Systematic resampling: indices j(i) of the first cumulative weight ≥ (i + u0)/N,
// u0 ∈ [0, 1). Weights must be normalised.
std::vector<int> SystematicResample(std::span<const double> weights, double u0);

}  // namespace semvs::dfd
