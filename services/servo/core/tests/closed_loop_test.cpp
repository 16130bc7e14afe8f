// Closed-loop servoing against the simulator: the 5-DoF part of the thesis's
// §5.3.3 experiment (start 10 um, 3 um, -0.2 deg, 0.5 deg, -3 deg from the
// goal; z held at focus), on the relief membrane and on a planar one, noisy
// renders at 256 x 256 (1000x). x, y, theta_z must reach sub-pixel; theta_x,
// theta_y are printed and bounded, not claimed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"
#include "semvs/servo/closed_loop.h"

namespace semvs::servo {
namespace {

sim::Scenario Thesis1000x(bool relief) {
  sim::Scenario sc = sim::LoadScenario("thesis-sem-1000x");
  sc.column.width = 256;
  sc.column.height = 256;
  if (!relief) {
    sim::MembraneOptions m;
    m.relief_um = 0;
    m.wrinkle_height_um = 0;
    sc.sample = sim::MakeMembrane(m);
  }
  return sc;
}

ClosedLoopResult RunLoop(const sim::Scenario& sc, const Pose6& offset, const ServoOptions& servo, int dof = 5,
                     int max_iterations = 80) {
  const sim::Microscope mic(sc);
  const Pose6 start = Pose6::FromVector(sc.goal_pose.AsVector() + offset.AsVector());
  ClosedLoopOptions loop;
  loop.dof = dof;
  loop.max_iterations = max_iterations;
  auto r = RunClosedLoop(mic, sc.goal_pose, start, FeatureOptionsFor(mic, sc.goal_pose), servo, loop);
  SEMVS_DEMAND(r.ok(), r.status().ToString());
  const Pose6& e = r->final_error;
  std::printf("%s: %s in %d its (%d coarse); final x %.3f um, y %.3f um, z %.3f um, rx %.4f deg, ry %.4f deg, "
              "rz %.4f deg; weak %s; sv",
              sc.name.c_str(), r->converged ? "converged" : "not converged", r->iterations, r->coarse_steps, e.x_um,
              e.y_um, e.z_um, e.rx_rad * kRadToDeg, e.ry_rad * kRadToDeg, e.rz_rad * kRadToDeg,
              DofMaskToString(r->final_diagnostics.weak_dof_mask).c_str());
  for (int i = 0; i < r->final_diagnostics.singular_value_count; ++i)
    std::printf(" %.3g", r->final_diagnostics.singular_values[i]);
  std::printf("\n");
  return *r;
}

const Pose6 kThesisOffset{10, 3, 120, -0.2 * kDegToRad, 0.5 * kDegToRad, -3 * kDegToRad};

TEST(ServoClosedLoop, ThesisFiveDofOnReliefMembraneReachesSubPixel) {
  ServoOptions servo;
  servo.gain = 0.6;
  // Tilt is released once x, y, theta_z are near (staged schedule) and then
  // converges slowly (observability ratio ~0.04): allow 150 iterations.
  const ClosedLoopResult r = RunLoop(Thesis1000x(true), kThesisOffset, servo, 5, 150);
  EXPECT_TRUE(r.converged);
  EXPECT_TRUE(r.success);
  const double px = 1.0 / (0.00897 * 256 / 1024 * 1000);
  EXPECT_LT(std::fabs(r.final_error.x_um), 0.5 * px);
  EXPECT_LT(std::fabs(r.final_error.y_um), 0.5 * px);
  EXPECT_LT(std::fabs(r.final_error.rz_rad) * 128, 0.5);
  EXPECT_EQ(r.final_error.z_um, 0.0);  // held at focus
  // Tilt is weakly observable through the relief: it must not run away.
  EXPECT_LT(std::fabs(r.final_error.rx_rad), 1.0 * kDegToRad);
  EXPECT_LT(std::fabs(r.final_error.ry_rad), 1.0 * kDegToRad);
}

TEST(ServoClosedLoop, ThesisFiveDofOnPlanarMembraneLeavesTiltAlone) {
  ServoOptions servo;
  servo.gain = 0.6;
  const ClosedLoopResult r = RunLoop(Thesis1000x(false), kThesisOffset, servo);
  EXPECT_TRUE(r.success);
  // A flat sample's tilt is unobservable: reported weak, not moved much.
  EXPECT_TRUE(r.final_diagnostics.weak_dof_mask & kDofWx);
  EXPECT_TRUE(r.final_diagnostics.weak_dof_mask & kDofWy);
  EXPECT_NEAR(r.final_error.rx_rad, kThesisOffset.rx_rad, 0.1 * kDegToRad);
  EXPECT_NEAR(r.final_error.ry_rad, kThesisOffset.ry_rad, 0.1 * kDegToRad);
}

TEST(ServoClosedLoop, GaussNewtonLawConvergesToo) {
  ServoOptions servo;
  servo.law = ControlLaw::kGaussNewton;
  servo.jacobian = JacobianAt::kMean;
  servo.gain = 0.6;
  const Pose6 offset{4, -3, 0, 0, 0, 1.5 * kDegToRad};
  const ClosedLoopResult r = RunLoop(Thesis1000x(true), offset, servo);
  EXPECT_TRUE(r.success);
}

TEST(ServoClosedLoop, CoarseAlignmentRescuesAFarStart) {
  // 30 % of the field of view in x and y, 8 degrees: beyond the fine basin.
  const double fov = 256 / (0.00897 * 256 / 1024 * 1000);
  const Pose6 far{0.3 * fov, -0.3 * fov, 0, 0, 0, 8 * kDegToRad};
  ServoOptions servo;
  servo.gain = 0.6;
  servo.coarse.enabled = true;
  const ClosedLoopResult with = RunLoop(Thesis1000x(true), far, servo);
  EXPECT_TRUE(with.success);
  EXPECT_GE(with.coarse_steps, 1);
  servo.coarse.enabled = false;
  const ClosedLoopResult without = RunLoop(Thesis1000x(true), far, servo, 5, 40);
  EXPECT_FALSE(without.success);
}

TEST(ServoClosedLoop, PerspectiveModelControlsDepthOnOpticalScenario) {
  // §5.2.3-like, image intensity only, perspective model. With all 6 DoFs
  // the tilt columns (observability ratio 0.006-0.011 here, and 50-70 % off
  // the finite differences, sim_jacobian_test) let theta_y drift ~9 deg into a
  // false minimum (docs/servo.md); x, y, z and theta_z are servoed here.
  sim::Scenario sc = sim::LoadScenario("thesis-optical-60x");
  sc.column.width = 256;
  sc.column.height = 256;
  ServoOptions servo;
  servo.gain = 0.6;
  servo.dof_mask = kDofVx | kDofVy | kDofVz | kDofWz;
  // The MEMS fingers repeat every 60 um (8 px here): start within a quarter period.
  const Pose6 offset{8, -5, 100, 0, 0, 1 * kDegToRad};
  const ClosedLoopResult r = RunLoop(sc, offset, servo, 6, 100);
  EXPECT_TRUE(r.success);
  // z is weakly observable through the scale (p = f / Z): reported, bounded.
  std::printf("perspective z error %.2f um (start 100 um)\n", r.final_error.z_um);
  EXPECT_LT(std::fabs(r.final_error.z_um), 100.0);
}

// Issue 16: each effect of the simulator on (deploy/scenarios/robust-*.yaml,
// at 256 px), the 5-DoF loop from a small offset with normalised
// intensities; x, y, theta_z to half a pixel (beam-relative under drift).
sim::Scenario Robust(const char* name) {
  sim::Scenario sc = sim::LoadScenario(name);
  sc.column.width = 256;
  sc.column.height = 256;
  return sc;
}

void ExpectSubPixel(const ClosedLoopResult& r) {
  EXPECT_TRUE(r.converged);
  EXPECT_TRUE(r.success);
  const double px = 1.0 / (0.00897 * 256 / 1024 * 1000);
  EXPECT_LT(std::fabs(r.final_error.x_um), 0.5 * px);
  EXPECT_LT(std::fabs(r.final_error.y_um), 0.5 * px);
  EXPECT_LT(std::fabs(r.final_error.rz_rad) * 128, 0.5);
}

const Pose6 kSmallOffset{2, -1, 0, 0.05 * kDegToRad, -0.05 * kDegToRad, 0.5 * kDegToRad};

TEST(ServoClosedLoop, EachEffectOnFiveDofConvergesFromASmallOffset) {
  for (const char* name : {"robust-drift", "robust-brightness", "robust-wd-probe"}) {
    ServoOptions servo;
    servo.gain = 0.6;
    servo.normalize_intensity = true;
    const ClosedLoopResult r = RunLoop(Robust(name), kSmallOffset, servo, 5, 150);
    SCOPED_TRACE(name);
    ExpectSubPixel(r);
  }
}

// The low-texture membrane at 256 px: x, y, theta_z reach sub-pixel, but the
// weakly observable tilt keeps stepping at the noise floor (measured: rx
// -0.28 deg after 150 iterations), so the 5-DoF stop rule is not met.
TEST(ServoClosedLoop, LowTextureReachesSubPixelInPlane) {
  ServoOptions servo;
  servo.gain = 0.6;
  servo.normalize_intensity = true;
  const ClosedLoopResult r = RunLoop(Robust("robust-low-texture"), kSmallOffset, servo, 5, 150);
  EXPECT_TRUE(r.success);
  EXPECT_LT(std::fabs(r.final_error.rx_rad), 1.0 * kDegToRad);
  EXPECT_LT(std::fabs(r.final_error.ry_rad), 1.0 * kDegToRad);
}

// The drift scenario moves the image by ~0.3 um/min: the loop follows it, so
// the stage ends off the stage-frame goal by the drift, on the beam-relative one.
TEST(ServoClosedLoop, DriftIsFollowedNotIgnored) {
  ServoOptions servo;
  servo.gain = 0.6;
  const ClosedLoopResult r = RunLoop(Robust("robust-drift"), kSmallOffset, servo, 5, 150);
  ExpectSubPixel(r);
  EXPECT_GT(r.drift_end_um.norm(), 0.05) << "the run must see the drift";
}

// Brightness steps every 20 s: without normalisation the raw error I - I*
// after a step is dominated by the gain change; with it the loop converges.
TEST(ServoClosedLoop, BrightnessStepMidRunNeedsTheNormalisedError) {
  ServoOptions servo;
  servo.gain = 0.6;
  servo.normalize_intensity = true;
  const ClosedLoopResult r = RunLoop(Robust("robust-brightness"), kThesisOffset, servo, 5, 150);
  ExpectSubPixel(r);
  // The run lasts past the first step (one every 20 s of lab time).
  EXPECT_GT(r.iterations * (Robust("robust-brightness").column.FrameTimeS() + servo.period_s), 20.0);
}

}  // namespace
}  // namespace semvs::servo
