// SimStage: the backend contract (Execute / Stop / Poll), time modes,
// repeatability (seeded), fault handling.
#include <gtest/gtest.h>

#include <cmath>

#include "semvs/stage/backend.h"

namespace semvs::stage {
namespace {

StageOptions Options(TimeMode mode, double repeat_um = 0) {
  StageOptions o;
  o.time_mode = mode;
  o.repeatability_um = repeat_um;
  o.repeatability_rad = 0;
  return o;
}

TEST(SimStage, FastModeCompletesAMoveAtTheNextPoll) {
  SimStage stage(Options(TimeMode::kFast), 100.0);
  ASSERT_TRUE(stage.Execute(Command::MoveAbsolute(1, {5000, 0, 0, 0, 0, 0}), 100.0).ok());
  const StageReport r = stage.Poll(100.0);  // no wall time has passed
  EXPECT_EQ(r.status.motion, MotionPhase::kSettled);
  EXPECT_NEAR(r.status.pose.x_um, 5000, 1e-9);
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].kind, EventKind::kDone);
  // The simulated clock jumped by the profile (2.6 s) plus the settle time.
  EXPECT_NEAR(r.status.time_s - 100.0, 2.6 + stage.options().settle_time_s, 1e-9);
  EXPECT_TRUE(stage.Poll(100.0).events.empty());  // each event is reported once
}

TEST(SimStage, RealTimeModeFollowsTheWallClock) {
  SimStage stage(Options(TimeMode::kRealTime), 0.0);
  ASSERT_TRUE(stage.Execute(Command::MoveAbsolute(1, {0, 2000, 0, 0, 0, 0}), 0.0).ok());
  StageReport r = stage.Poll(0.5);
  EXPECT_EQ(r.status.motion, MotionPhase::kMoving);
  EXPECT_GT(r.status.pose.y_um, 0);
  EXPECT_LT(r.status.pose.y_um, 2000);
  EXPECT_TRUE(r.events.empty());
  r = stage.Poll(1.1);  // 1.1 s profile + 20 ms settle not yet over
  EXPECT_EQ(r.status.motion, MotionPhase::kSettling);
  r = stage.Poll(1.2);
  EXPECT_EQ(r.status.motion, MotionPhase::kSettled);
  EXPECT_EQ(r.events.size(), 1u);
}

TEST(SimStage, FastModeRunsVelocityAndTheWatchdogOnTheWallClock) {
  SimStage stage(Options(TimeMode::kFast), 10.0);
  ASSERT_TRUE(stage.Execute(Command::Velocity(1, (Twist6() << 100, 0, 0, 0, 0, 0).finished(), 0.2), 10.0).ok());
  StageReport r = stage.Poll(10.1);
  EXPECT_EQ(r.status.motion, MotionPhase::kMoving);
  EXPECT_NEAR(r.status.velocity[0], 100, 1e-9);
  r = stage.Poll(10.25);  // watchdog fired at 10.2; brake and settle skipped at once
  EXPECT_EQ(r.status.motion, MotionPhase::kSettled);
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].kind, EventKind::kAborted);
  EXPECT_NE(r.events[0].reason.find("watchdog"), std::string::npos);
}

TEST(SimStage, StopHaltsAndIsReportedOnTheActiveCommand) {
  SimStage stage(Options(TimeMode::kRealTime), 0.0);
  ASSERT_TRUE(stage.Execute(Command::Velocity(7, (Twist6() << 0, 0, -200, 0, 0, 0).finished(), 1.0), 0.0).ok());
  stage.Poll(0.3);
  stage.Stop("operator pressed stop", 0.3);
  StageReport r = stage.Poll(0.3);
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].command_id, 7u);
  EXPECT_EQ(r.events[0].reason, "stop: operator pressed stop");
  r = stage.Poll(0.31);  // 200 um/s brakes in 1 ms at 200000 um/s^2
  EXPECT_TRUE(r.status.velocity.isZero(0.0));
  const double z = r.status.pose.z_um;
  EXPECT_EQ(stage.Poll(5.0).status.pose.z_um, z);
}

TEST(SimStage, RefusedCommandMovesNothing) {
  SimStage stage(Options(TimeMode::kFast), 0.0);
  ASSERT_TRUE(stage.Execute(Command::MoveAbsolute(1, {10, 20, 30, 0, 0, 0}), 0.0).ok());
  const Pose6 before = stage.Poll(0.0).status.pose;
  const Status st = stage.Execute(Command::MoveRelative(2, {0, 0, 3000, 0, 0, 0}), 0.0);
  EXPECT_EQ(st.code(), StatusCode::kRefused);
  const StageReport r = stage.Poll(1.0);
  EXPECT_TRUE(r.events.empty());
  EXPECT_EQ(r.status.pose.AsVector(), before.AsVector());
  EXPECT_EQ(r.status.last_command_id, 1u);
}

TEST(SimStage, RepeatabilityIsSeededAndHasTheConfiguredSpread) {
  const double sigma = 0.05;  // um, large enough to see through the 1 nm grid
  auto landings = [&](uint64_t seed, bool with_refusals) {
    StageOptions o = Options(TimeMode::kFast, sigma);
    o.seed = seed;
    SimStage stage(o, 0.0);
    std::vector<double> x;
    for (int k = 0; k < 400; ++k) {
      const double target = (k % 2) ? 100.0 : -100.0;
      if (with_refusals) {
        EXPECT_FALSE(stage.Execute(Command::MoveAbsolute(1000 + k, {1e9, 0, 0, 0, 0, 0}), 0).ok());
      }
      EXPECT_TRUE(stage.Execute(Command::MoveAbsolute(k + 1, {target, 0, 0, 0, 0, 0}), 0.0).ok());
      x.push_back(stage.Poll(0.0).status.pose.x_um - target);
    }
    return x;
  };
  const std::vector<double> a = landings(7, false), b = landings(7, true), c = landings(8, false);
  EXPECT_EQ(a, b);  // same seed, same landings; refusals draw nothing
  EXPECT_NE(a, c);
  double mean = 0, var = 0;
  for (double e : a) mean += e / a.size();
  for (double e : a) var += (e - mean) * (e - mean) / (a.size() - 1);
  EXPECT_NEAR(mean, 0, 4 * sigma / std::sqrt(400.0));
  EXPECT_NEAR(std::sqrt(var), sigma, 0.15 * sigma);
}

TEST(SimStage, InjectedFaultRefusesMotionUntilStopped) {
  SimStage stage(Options(TimeMode::kRealTime), 0.0);
  ASSERT_TRUE(stage.Execute(Command::MoveAbsolute(1, {1000, 0, 0, 0, 0, 0}), 0.0).ok());
  stage.InjectFaultForTest("amplifier overtemperature", 0.2);
  StageReport r = stage.Poll(0.2);
  EXPECT_EQ(r.status.motion, MotionPhase::kFault);
  EXPECT_EQ(r.status.fault, "amplifier overtemperature");
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].kind, EventKind::kAborted);
  const Status st = stage.Execute(Command::MoveAbsolute(2, {0, 0, 0, 0, 0, 0}), 0.3);
  EXPECT_EQ(st.code(), StatusCode::kRefused);
  stage.Stop("acknowledge", 0.4);
  EXPECT_EQ(stage.Poll(0.4).status.motion, MotionPhase::kSettled);
  EXPECT_TRUE(stage.Execute(Command::MoveAbsolute(3, {0, 0, 0, 0, 0, 0}), 0.5).ok());
}

TEST(SimStage, ClockSteppingBackDoesNotRunTimeBackwards) {
  SimStage stage(Options(TimeMode::kRealTime), 5.0);
  ASSERT_TRUE(stage.Execute(Command::MoveAbsolute(1, {100, 0, 0, 0, 0, 0}), 5.0).ok());
  const double x1 = stage.Poll(5.05).status.pose.x_um;
  EXPECT_EQ(stage.Poll(4.0).status.pose.x_um, x1);
}

TEST(SimStage, InvalidOptionsThrowInputError) {
  StageOptions o;
  o.resolution_um = -1;
  EXPECT_THROW(SimStage(o, 0.0), InputError);
}

}  // namespace
}  // namespace semvs::stage
