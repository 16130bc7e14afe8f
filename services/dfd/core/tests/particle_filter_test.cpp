#include "semvs/dfd/particle_filter.h"

#include <cmath>
#include <numeric>

#include <gtest/gtest.h>

namespace semvs::dfd {
namespace {

// Observation model: a G(Z) peaked at 0, monotonic on Z < 0.
double H(double z) { return 2.0 / (1.0 + 1e-4 * z * z); }

ParticleFilterOptions Opts() {
  ParticleFilterOptions o;
  o.num_particles = 300;
  o.init_z_min_um = -150;
  o.init_z_max_um = 0;
  o.z_min_um = -150;
  o.z_max_um = 0;
  o.tau = 1.0 / (2 * 0.01 * 0.01);
  o.seed = 42;
  return o;
}

TEST(SystematicResample, FirstCumulativeWeightAboveEachDraw) {
  const std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
  // draws (i + 0.5)/4 = .125 .375 .625 .875 against cumulative .1 .3 .6 1.0
  EXPECT_EQ(SystematicResample(w, 0.5), (std::vector<int>{1, 2, 3, 3}));
  EXPECT_EQ(SystematicResample(w, 0.0), (std::vector<int>{0, 1, 2, 3}));
  const std::vector<double> one = {0, 0, 1, 0};
  EXPECT_EQ(SystematicResample(one, 0.99), (std::vector<int>{2, 2, 2, 2}));
}

TEST(ParticleFilter, EffectiveSampleSize) {
  EXPECT_DOUBLE_EQ(EffectiveSampleSize(std::vector<double>(4, 0.25)), 4.0);
  EXPECT_DOUBLE_EQ(EffectiveSampleSize(std::vector<double>{1, 0, 0, 0}), 1.0);
}

TEST(ParticleFilter, WeightsStayNormalisedAndResampleOnLowEss) {
  auto s = InitParticleFilter(Opts());
  ASSERT_TRUE(s.ok());
  ParticleFilterState st = *s;
  EXPECT_EQ(st.particles.size(), 300u);
  for (int k = 0; k < 5; ++k) {
    auto n = ParticleFilterStep(st, H(-80), 0.1, H, Opts());
    ASSERT_TRUE(n.ok());
    st = *n;
    const double sum = std::accumulate(st.weights.begin(), st.weights.end(), 0.0);
    EXPECT_NEAR(sum, 1.0, 1e-12);
  }
  // A sharp likelihood collapses the ESS at the first step: it must have resampled.
  EXPECT_GE(st.resamples, 1);
  EXPECT_LT(st.last_ess, 0.5 * 300);
}

TEST(ParticleFilter, NoResamplingWhenTheLikelihoodIsFlat) {
  ParticleFilterOptions o = Opts();
  o.tau = 1e-12;
  ParticleFilterState st = *InitParticleFilter(o);
  for (int k = 0; k < 3; ++k) st = *ParticleFilterStep(st, 1.0, 0.1, H, o);
  EXPECT_EQ(st.resamples, 0);
  EXPECT_NEAR(st.last_ess, 300, 1e-6);
}

TEST(ParticleFilter, FixedSeedIsReproducibleAndSeedsDiffer) {
  auto run = [](uint64_t seed) {
    ParticleFilterOptions o = Opts();
    o.seed = seed;
    ParticleFilterState st = *InitParticleFilter(o);
    for (int k = 0; k < 10; ++k) st = *ParticleFilterStep(st, H(-60 + k), 0.1, H, o);
    return EstimateState(st).z_um;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

TEST(ParticleFilter, ConvergesOnASimulatedDepthTrajectoryAndBeatsInversion) {
  const ParticleFilterOptions o = Opts();
  ParticleFilterState st = *InitParticleFilter(o);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.01);
  double se_pf = 0, se_inv = 0;
  int n = 0;
  for (int k = 0; k < 120; ++k) {
    const double z = -120 + 80 * std::sin(0.03 * k) * std::sin(0.03 * k);  // in [−120, −40]
    const double obs = H(z) + noise(rng);
    st = *ParticleFilterStep(st, obs, 0.1, H, o);
    // Direct inversion of H on Z < 0.
    const double ratio = std::clamp(2.0 / obs - 1.0, 0.0, 1e9);
    const double z_inv = std::max(-150.0, -std::sqrt(ratio / 1e-4));
    if (k >= 20) {
      const double zf = EstimateState(st).z_um;
      se_pf += (zf - z) * (zf - z);
      se_inv += (z_inv - z) * (z_inv - z);
      ++n;
    }
  }
  const double rmse_pf = std::sqrt(se_pf / n), rmse_inv = std::sqrt(se_inv / n);
  EXPECT_LT(rmse_pf, 3.0);
  EXPECT_LT(rmse_pf, rmse_inv);
}

TEST(ParticleFilter, BadInput) {
  ParticleFilterOptions o = Opts();
  o.num_particles = 1;
  EXPECT_EQ(InitParticleFilter(o).status().code(), StatusCode::kInvalidInput);
  ParticleFilterState st = *InitParticleFilter(Opts());
  EXPECT_EQ(ParticleFilterStep(st, 1.0, 0.0, H, Opts()).status().code(), StatusCode::kInvalidInput);
  EXPECT_EQ(ParticleFilterStep(st, NAN, 0.1, H, Opts()).status().code(), StatusCode::kInvalidInput);
  EXPECT_EQ(ParticleFilterStep(ParticleFilterState{}, 1.0, 0.1, H, Opts()).status().code(),
            StatusCode::kInvalidInput);
  // All likelihoods underflow: weights reset to uniform, no NaN.
  ParticleFilterOptions sharp = Opts();
  sharp.tau = 1e300;
  auto r = ParticleFilterStep(st, 1e6, 0.1, H, sharp);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->resets, 1);
  EXPECT_NEAR(r->weights[0], 1.0 / 300, 1e-15);
}

}  // namespace
}  // namespace semvs::dfd
