// The in-process hybrid loop against the simulator: both modes reach the
// issue's figures from a small offset on the relief sample (height map
// given), and the z refinement lands on the goal, not on the G peak.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sim/sim_position.h"

namespace semvs::supervisor {
namespace {

SimPositionOptions Small(bool continuous) {
  SimPositionOptions o;
  o.scenario = "thesis-sem-1000x";
  o.override_start = true;
  o.start_offset = Pose6::ParseCliDegrees("2,-1,30,0.1,-0.1,0.5");
  o.use_depth = true;
  o.continuous = continuous;
  o.seed = 3;
  o.hybrid.max_iterations = 120;
  return o;
}

void ExpectAtGoal(const SimPositionResult& r) {
  EXPECT_TRUE(r.converged) << r.final_stage;
  EXPECT_LT(std::abs(r.final_error.x_um), 0.1);
  EXPECT_LT(std::abs(r.final_error.y_um), 0.1);
  EXPECT_LT(std::abs(r.final_error.z_um), 2.0);
  EXPECT_LT(std::abs(r.final_error.rz_rad), 0.005 * kDegToRad);
  EXPECT_LT(std::abs(r.final_error.rx_rad), 0.05 * kDegToRad) << "relief + height map: tilt is corrected";
  EXPECT_LT(std::abs(r.final_error.ry_rad), 0.05 * kDegToRad);
}

TEST(SimPosition, StepModeReachesTheGoal) {
  auto r = RunSimPosition(Small(false));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectAtGoal(*r);
  // The simulator's G peaks off the goal (relief): teach measured it.
  EXPECT_GT(std::abs(r->g_peak_offset_um), 0.3);
}

TEST(SimPosition, ContinuousModeReachesTheGoal) {
  auto r = RunSimPosition(Small(true));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectAtGoal(*r);
  EXPECT_GT(r->sim_time_s, 0);
}

// The second mode: x, y, θz from the tracker's pose (after the coarse step),
// z by gradient; tilt is not observed by the tracker and stays where it was.
TEST(SimPosition, PoseBasedModeFromTheTrackerReachesXYAndRz) {
  SimPositionOptions o = Small(false);
  o.use_depth = false;
  o.coarse = true;
  o.pose_based = true;
  auto r = RunSimPosition(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->converged) << r->final_stage;
  EXPECT_LT(std::abs(r->final_error.x_um), 0.1);
  EXPECT_LT(std::abs(r->final_error.y_um), 0.1);
  EXPECT_LT(std::abs(r->final_error.z_um), 2.0);
  EXPECT_LT(std::abs(r->final_error.rz_rad), 0.02 * kDegToRad);
  // Held: only the stage core's resolution and repeatability (1 urad each) move it.
  EXPECT_NEAR(r->final_error.rx_rad, r->start_error.rx_rad, 5e-6) << "tilt is held in this mode";
}

// The in-process run goes through the shipped loop and the stage core: the
// law's stage sequence is the three-stage schedule, and what moved was the
// stage core's model (its lab time includes the moves and settling).
TEST(SimPosition, RunsTheShippedLoopOnTheStageCore) {
  auto r = RunSimPosition(Small(false));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_GE(r->stages.size(), 4u);
  EXPECT_EQ(r->stages[0].stage, Stage::kDepth);
  EXPECT_EQ(r->stages[1].stage, Stage::kInPlane);
  EXPECT_EQ(r->stages[2].stage, Stage::kAll);
  EXPECT_EQ(r->stages.back().stage, Stage::kConverged);
  EXPECT_EQ(r->stages.back().first_iteration, r->iterations);
  EXPECT_STREQ(SimPositionResult::kActuator, "stage core");
}

TEST(SimPosition, BadOptionsAreRefused) {
  SimPositionOptions o = Small(false);
  o.hybrid.lambda = 0;
  EXPECT_FALSE(RunSimPosition(o).ok());
}

// Issue 16: each effect on, the hybrid loop from the small offset with the
// normalised laws: x, y, theta_z (beam-relative under drift) and z within the
// issue's figures for every effect. Brightness needed G read under one
// brightness (MeasureGPeak's up-and-down sweep taken again on a jump of the
// frame mean; the refinement likewise): before, z ended 6.5 um off.
TEST(SimPosition, EachEffectOnTheHybridLoopConverges) {
  struct Case {
    const char* name;
    double z_tol_um;
  };
  for (const Case c : {Case{"robust-drift", 2.0}, Case{"robust-wd-probe", 2.0}, Case{"robust-brightness", 2.0},
                       Case{"robust-low-texture", 2.0}}) {
    SCOPED_TRACE(c.name);
    SimPositionOptions o = Small(false);
    o.scenario = c.name;
    o.normalize = true;
    o.hybrid.max_iterations = 150;
    auto r = RunSimPosition(o);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    std::printf("%s: %s, %d it, %.1f s; x %.4f y %.4f z %.3f um rz %.5f deg\n", c.name, r->final_stage.c_str(),
                r->iterations, r->sim_time_s, r->final_error.x_um, r->final_error.y_um, r->final_error.z_um,
                r->final_error.rz_rad * kRadToDeg);
    EXPECT_TRUE(r->converged) << r->final_stage;
    EXPECT_LT(std::abs(r->final_error.x_um), 0.1);
    EXPECT_LT(std::abs(r->final_error.y_um), 0.1);
    EXPECT_LT(std::abs(r->final_error.z_um), c.z_tol_um);
    EXPECT_LT(std::abs(r->final_error.rz_rad), 0.005 * kDegToRad);
  }
}

// Issue 16, §5.2: the optical 60x scenario under the perspective model
// from its tilted start (2 mm in z, 0.5 deg about x and y, 2 deg about z)
// converges in all six DoFs to the thesis's optical figures (x, y < 0.6 um,
// z < 1 um, every angle < 0.01 deg). Seed 3 ended at ry -0.027 deg, z 1.6 um
// before the perspective laws and the averaged teach (docs/supervisor.md).
TEST(SimPosition, OpticalTiltIsCorrectedInAllSixDofs) {
  SimPositionOptions o;
  o.scenario = "thesis-optical-60x-tilt";
  o.seed = 3;
  auto r = RunSimPosition(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const Pose6& e = r->final_error;
  std::printf("optical tilt: %s, %d it; x %.4f y %.4f z %.3f um, rx %.5f ry %.5f rz %.5f deg\n",
              r->final_stage.c_str(), r->iterations, e.x_um, e.y_um, e.z_um, e.rx_rad * kRadToDeg,
              e.ry_rad * kRadToDeg, e.rz_rad * kRadToDeg);
  EXPECT_TRUE(r->converged) << r->final_stage;
  EXPECT_LT(std::abs(e.x_um), 0.6);
  EXPECT_LT(std::abs(e.y_um), 0.6);
  EXPECT_LT(std::abs(e.z_um), 1.0);
  for (double a : {e.rx_rad, e.ry_rad, e.rz_rad}) EXPECT_LT(std::abs(a), 0.01 * kDegToRad);
  SimPositionOptions bad = o;
  bad.teach_frame_averaging = -1;
  EXPECT_FALSE(RunSimPosition(bad).ok());
}

}  // namespace
}  // namespace semvs::supervisor
