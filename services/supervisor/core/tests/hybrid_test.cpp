#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "semvs/supervisor/hybrid.h"

namespace semvs::supervisor {
namespace {

// A synthetic G(z) peaked at z_focus (the desired image's depth), like the
// Gaussian-defocus gradient of ch. 4: G = G* / (1 + ((z − z_f)/w)²).
double G(double z, double z_focus, double g_star = 100, double w = 40) {
  const double d = (z - z_focus) / w;
  return g_star / (1 + d * d);
}

TEST(QuadraticPeak, FindsVertexAndRefusesConvexOrFlat) {
  std::deque<ZSample> s;
  for (double z : {-10.0, -5.0, 0.0, 5.0, 10.0}) s.push_back({z, -(z - 2.0) * (z - 2.0)});
  auto p = QuadraticPeak(s, 5);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(*p, 2.0, 1e-9);
  for (auto& x : s) x.g = -x.g;
  EXPECT_FALSE(QuadraticPeak(s, 5).ok());
  std::deque<ZSample> flat{{1, 1}, {1, 2}, {1, 3}};
  EXPECT_FALSE(QuadraticPeak(flat, 3).ok());
}

// Stage 1 drives z to the G peak from either side, starting 120 µm away.
void DepthFrom(double start_offset_um) {
  HybridOptions o;
  HybridState s;
  const double z_focus = -start_offset_um;  // z is accumulated from the start
  double z = 0;
  for (int i = 0; i < 40 && s.stage == Stage::kDepth; ++i) {
    Observation obs;
    obs.g = G(z, z_focus);
    obs.g_desired = 100;
    obs.error_mean_abs = 50;
    auto c = HybridStep(obs, s, o);
    z += c.step[2];
    EXPECT_EQ(c.step.head<2>().norm() + c.step.tail<3>().norm(), 0) << "stage 1 moves z only";
    s = c.next;
  }
  EXPECT_EQ(s.stage, Stage::kInPlane);
  EXPECT_NEAR(z, z_focus, 0.25 * o.depth_of_field_um) << "from " << start_offset_um;
}

TEST(Hybrid, DepthStageConvergesFromAbove) { DepthFrom(120); }
TEST(Hybrid, DepthStageConvergesFromBelow) { DepthFrom(-120); }

TEST(Hybrid, InPlaneStageAppliesTheIntensityTwistOnly) {
  HybridOptions o;
  HybridState s;
  s.stage = Stage::kInPlane;
  Observation obs;
  obs.g = obs.g_desired = 100;
  obs.error_mean_abs = 30;
  obs.intensity_twist << 2, -1, 0, 1e-3, 0, -2e-3;
  obs.period_s = 1;
  auto c = HybridStep(obs, s, o);
  EXPECT_DOUBLE_EQ(c.step[0], o.lambda * 2);
  EXPECT_DOUBLE_EQ(c.step[5], o.lambda * -2e-3);
  EXPECT_EQ(c.step[2], 0);
}

TEST(Hybrid, ZeroErrorAtGoalConvergesWithZeroInPlaneSteps) {
  HybridOptions o;
  HybridState s;
  s.stage = Stage::kAll;
  Observation obs;
  obs.g = obs.g_desired = 100;  // a flat G: the z refinement keeps its centre
  obs.error_mean_abs = 0.5;
  bool done = false;
  double z = 0;
  int i = 0;
  for (; i < 40 && !done; ++i) {
    auto c = HybridStep(obs, s, o);
    EXPECT_EQ(c.step.head<2>().norm() + c.step.tail<3>().norm(), 0);
    z += c.step[2];
    done = c.done;
    s = c.next;
  }
  EXPECT_TRUE(done);
  EXPECT_EQ(s.stage, Stage::kConverged);
  EXPECT_NEAR(z, 0, 1e-9) << "the refinement returns to the centre on a flat G";
  // Plateau first (the error stopped improving), then 3N refinement frames, then settle.
  EXPECT_EQ(i, (o.plateau_iterations + 1) + 3 * o.z_refine_frames + o.settle_iterations + 2);
}

// Stage 3's final z refinement lands on the G peak minus the taught offset,
// from a start a few µm off where the run's own samples are one-sided.
TEST(Hybrid, ZRefinementFindsThePeakMinusTheTaughtOffset) {
  for (double offset : {0.0, -1.5, 6.0}) {
    HybridOptions o;
    o.g_peak_offset_um = offset;
    HybridState s;
    s.stage = Stage::kAll;
    const double z_goal = 4.0;                 // accumulated z of the goal
    const double z_peak = z_goal + offset;     // where G peaks
    double z = 0;
    bool done = false;
    for (int i = 0; i < 80 && !done; ++i) {
      Observation obs;
      obs.g = G(z, z_peak, 100, 60);
      obs.g_desired = G(z_goal, z_peak, 100, 60);
      obs.error_mean_abs = 0.5;
      auto c = HybridStep(obs, s, o);
      z += c.step[2];
      done = c.done;
      s = c.next;
    }
    EXPECT_EQ(s.stage, Stage::kConverged) << offset;
    EXPECT_NEAR(z, z_goal, 0.3) << "offset " << offset;
  }
}

// A gain step during the refinement (G × 1.3, the frame mean × 1.08 from
// the 2nd refinement frame on): without the brightness check the vertex is
// read across two gains and lands well off; with it the refinement starts
// again under the new gain and lands on the peak.
TEST(Hybrid, ZRefinementStartsAgainAfterABrightnessChange) {
  auto run = [](double max_change, int* restarts) {
    HybridOptions o;
    o.max_brightness_change = max_change;
    HybridState s;
    s.stage = Stage::kAll;
    const double z_goal = 4.0;
    double z = 0;
    int refine_frames = 0;
    bool done = false;
    for (int i = 0; i < 80 && !done; ++i) {
      const bool stepped = s.refine_slot >= 0 && ++refine_frames > 1;
      Observation obs;
      obs.g = G(z, z_goal, 100, 60) * (stepped ? 1.3 : 1.0);
      obs.g_desired = G(z_goal, z_goal, 100, 60);
      obs.error_mean_abs = 0.5;
      obs.mean_grey = stepped ? 108 : 100;
      auto c = HybridStep(obs, s, o);
      z += c.step[2];
      done = c.done;
      s = c.next;
    }
    EXPECT_EQ(s.stage, Stage::kConverged);
    *restarts = s.brightness_restarts;
    return z - z_goal;
  };
  int restarts = 0;
  const double blind = run(0.5, &restarts);  // a 50 % threshold: the 8 % step is not seen
  EXPECT_EQ(restarts, 0);
  EXPECT_GT(std::abs(blind), 0.5) << "the fake's step should bias the blind refinement";
  const double checked = run(0.01, &restarts);
  EXPECT_EQ(restarts, 1);
  EXPECT_NEAR(checked, 0, 0.15) << "blind " << blind;
}

// Continuous mode: the stage reaches each z target one frame late and the
// law sees the measured z; frames taken on the way are not counted.
TEST(Hybrid, ZRefinementWithALaggingStageUsesTheMeasuredZ) {
  HybridOptions o;
  o.g_peak_offset_um = -1.5;
  HybridState s;
  s.stage = Stage::kAll;
  const double z_goal = 3.0, z_peak = z_goal + o.g_peak_offset_um;
  double z = 0, target = 0;  // the stage is at z; it reaches `target` next frame
  bool done = false;
  for (int i = 0; i < 120 && !done; ++i) {
    Observation obs;
    obs.g = G(z, z_peak, 100, 60);
    obs.g_desired = G(z_goal, z_peak, 100, 60);
    obs.error_mean_abs = 0.5;
    obs.z_measured_um = z;
    auto c = HybridStep(obs, s, o);
    const double z_frame = z;
    z = target;                    // the last command's target is reached now
    target = z_frame + c.step[2];  // this one: the frame's z + the step (latency compensated)
    done = c.done;
    s = c.next;
  }
  EXPECT_EQ(s.stage, Stage::kConverged);
  EXPECT_NEAR(target, z_goal, 0.3);
}

TEST(Hybrid, InvalidServoOutputIsNeverConvergence) {
  HybridOptions o;
  HybridState s;
  s.stage = Stage::kAll;
  Observation obs;
  obs.g = obs.g_desired = 100;
  obs.intensity_valid = false;  // zero twist, zero error: a refusal, not a result
  for (int i = 0; i < 3 * o.settle_iterations; ++i) s = HybridStep(obs, s, o).next;
  EXPECT_NE(s.stage, Stage::kConverged);
}

TEST(Hybrid, GrowingErrorIsDivergence) {
  HybridOptions o;
  HybridState s;
  s.stage = Stage::kAll;
  Observation obs;
  obs.g = obs.g_desired = 100;
  obs.intensity_twist << 1, 0, 0, 0, 0, 0;
  obs.error_mean_abs = 1;
  s = HybridStep(obs, s, o).next;
  obs.error_mean_abs = 10;
  HybridCommand c;
  for (int i = 0; i < o.diverge_iterations; ++i) {
    c = HybridStep(obs, s, o);
    s = c.next;
  }
  EXPECT_TRUE(c.done);
  EXPECT_EQ(s.stage, Stage::kDiverged);
  EXPECT_EQ(c.step.norm(), 0) << "no step on divergence";
}

// An error seen while the depth stage moves z is no best for divergence: the
// in-plane stage's larger (and falling) errors do not end the run.
TEST(Hybrid, ALowErrorInTheDepthStageIsNoBestToDivergeFrom) {
  HybridOptions o;
  HybridState s;
  s.stage = Stage::kDepth;
  Observation obs;
  obs.g = obs.g_desired = 100;
  obs.intensity_valid = true;
  obs.intensity_twist << 1, 0, 0, 0, 0, 0;
  obs.error_mean_abs = 1;
  s = HybridStep(obs, s, o).next;
  EXPECT_EQ(s.worse, 0);
  s.stage = Stage::kAll;
  HybridCommand c;
  for (int i = 0; i < 2 * o.diverge_iterations; ++i) {
    obs.error_mean_abs = 10 - 0.1 * i;  // falling, but above 3x the depth stage's 1
    c = HybridStep(obs, s, o);
    s = c.next;
  }
  EXPECT_NE(s.stage, Stage::kDiverged) << c.event;
  // Growing from the in-plane stage's own best still is divergence.
  obs.error_mean_abs = 10 * o.diverge_factor;
  for (int i = 0; i < o.diverge_iterations; ++i) {
    c = HybridStep(obs, s, o);
    s = c.next;
  }
  EXPECT_EQ(s.stage, Stage::kDiverged);
}

TEST(Hybrid, GainIsScheduledNearTheGoal) {
  HybridOptions o;
  HybridState s;
  s.stage = Stage::kAll;
  Observation obs;
  obs.g_desired = 100;
  obs.g = 99.5;
  EXPECT_DOUBLE_EQ(HybridStep(obs, s, o).z_gain, o.lambda_z * o.schedule_factor);
  obs.g = 50;
  EXPECT_DOUBLE_EQ(HybridStep(obs, s, o).z_gain, o.lambda_z);
}

TEST(Hybrid, PoseLawStepsBackOnTheObservedDoFsOnly) {
  const Pose6 goal{1, 2, 3, 0.01, 0.02, 0.03};
  const Pose6 est{2, 1, 50, 0.5, -0.5, 0.05};
  const Twist6 t = PoseLawStep(est, goal, 0.5);
  EXPECT_DOUBLE_EQ(t[0], -0.5);
  EXPECT_DOUBLE_EQ(t[1], 0.5);
  EXPECT_DOUBLE_EQ(t[5], -0.5 * 0.02);
  EXPECT_EQ(t[2], 0) << "z is the gradient task's";
  EXPECT_EQ(t[3], 0) << "tilt is not observed";
  EXPECT_EQ(t[4], 0);
  EXPECT_EQ(PoseLawStep(goal, goal, 0.8).norm(), 0);
}

TEST(Hybrid, OptionsValidation) {
  HybridOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.lambda_z = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = HybridOptions{};
  o.z_refine_fraction = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(why.empty());
  for (auto bad : std::vector<std::function<void(HybridOptions&)>>{
           [](HybridOptions& h) { h.z_bin_um = 0; }, [](HybridOptions& h) { h.inplane_done_error = NAN; },
           [](HybridOptions& h) { h.converge_rotation_rad = 0; }, [](HybridOptions& h) { h.plateau_tolerance = 1; },
           [](HybridOptions& h) { h.plateau_iterations = 0; }, [](HybridOptions& h) { h.g_peak_offset_um = INFINITY; },
           [](HybridOptions& h) { h.schedule_threshold = -1; }, [](HybridOptions& h) { h.inplane_min_iterations = -1; }}) {
    o = HybridOptions{};
    bad(o);
    EXPECT_FALSE(o.IsValid(&why));
  }
  o = HybridOptions{};
  o.tilt_mean_window = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("tilt_mean_window"), std::string::npos);
}

// Stage 3 on a plateau (constant error, flat G) with the given intensity
// twist every frame; returns the iterations until converged (0: not in 60).
int ItersToConvergeOnAPlateau(const HybridOptions& o, const std::function<Twist6(int)>& twist) {
  HybridState s;
  s.stage = Stage::kAll;
  for (int i = 0; i < 60; ++i) {
    Observation obs;
    obs.g = obs.g_desired = 100;
    obs.error_mean_abs = 0.5;
    obs.intensity_twist = twist(i);
    auto c = HybridStep(obs, s, o);
    s = c.next;
    if (c.done) return s.stage == Stage::kConverged ? i + 1 : 0;
  }
  return 0;
}

// Issue 16 (perspective): a tilt still being removed on the plateau holds
// convergence back when tilt_mean_window is set; tilt noise (steps of
// alternating sign) does not; without the window the plateau releases both.
TEST(Hybrid, TiltMustSettleOnThePlateauWithAMeanWindow) {
  HybridOptions o;
  const auto steady = [](int) {
    Twist6 t = Twist6::Zero();
    t[3] = 2e-4;  // rad/s: a step of lambda * schedule * 2e-4 > converge_rotation_rad
    return t;
  };
  const auto noise = [](int i) {
    Twist6 t = Twist6::Zero();
    t[3] = (i % 2 ? 1 : -1) * 2e-3;
    return t;
  };
  ASSERT_GT(o.lambda * o.schedule_factor * 2e-4, o.converge_rotation_rad);
  EXPECT_GT(ItersToConvergeOnAPlateau(o, steady), 0) << "window off: the plateau releases the tilt";
  o.tilt_mean_window = 6;
  EXPECT_EQ(ItersToConvergeOnAPlateau(o, steady), 0) << "a steady tilt step is error still being removed";
  EXPECT_GT(ItersToConvergeOnAPlateau(o, noise), 0) << "alternating tilt steps average out";
}

// Issue 16 (perspective): after the G refinement, z follows the intensity
// law's v_z, and convergence waits for its steps to be small.
TEST(Hybrid, ZFromTheIntensityLawAfterTheRefinement) {
  HybridOptions o;
  o.z_by_intensity_final = true;
  const auto vz = [](double v) {
    return [v](int) {
      Twist6 t = Twist6::Zero();
      t[2] = v;
      return t;
    };
  };
  EXPECT_EQ(ItersToConvergeOnAPlateau(o, vz(0.5)), 0) << "z still moving by intensity";
  EXPECT_GT(ItersToConvergeOnAPlateau(o, vz(0.0)), 0);
  HybridState s;
  s.stage = Stage::kAll;
  s.refine_slot = 3;  // refinement done
  s.plateau = o.plateau_iterations;
  s.plateau_ref = 0.5;  // on the plateau: the error below does not improve on it
  Observation obs;
  obs.g = obs.g_desired = 100;
  obs.error_mean_abs = 0.5;
  obs.intensity_twist[2] = 0.5;
  auto c = HybridStep(obs, s, o);
  EXPECT_NEAR(c.step[2], o.lambda * o.schedule_factor * 0.5, 1e-12);
  o.z_by_intensity_final = false;
  c = HybridStep(obs, s, o);
  EXPECT_NEAR(c.step[2], s.refine_target_um - s.z_um, 1e-12) << "off: z held at the refinement's target";
}

}  // namespace
}  // namespace semvs::supervisor
