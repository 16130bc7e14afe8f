// Validation: what the stage refuses, and that the reason says why.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "semvs/stage/motion.h"

namespace semvs::stage {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

StageOptions Exact() {
  StageOptions o;
  o.repeatability_um = 0;
  o.repeatability_rad = 0;
  return o;
}

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(StageLimits, DefaultsAreTable51) {
  const Limits l;
  EXPECT_DOUBLE_EQ(l.travel[0].max, 6000);
  EXPECT_DOUBLE_EQ(l.travel[1].min, -6000);
  EXPECT_DOUBLE_EQ(l.travel[2].max, 3000);
  EXPECT_NEAR(l.travel[3].max * kRadToDeg, 8, 1e-12);
  EXPECT_NEAR(l.travel[4].min * kRadToDeg, -8, 1e-12);
  EXPECT_NEAR(l.travel[5].max * kRadToDeg, 15, 1e-12);
  const StageOptions o;
  EXPECT_DOUBLE_EQ(o.resolution_um, 0.001);
  EXPECT_DOUBLE_EQ(o.resolution_rad, 1e-6);
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
}

TEST(StageValidate, TargetsInsideTravelAndOnItsBoundaryAreAccepted) {
  const StageOptions o = Exact();
  const MotionState s = InitialState(o);
  EXPECT_TRUE(Validate(Command::MoveAbsolute(1, {100, -200, 300, 0.01, -0.02, 0.1}), s, o).ok());
  EXPECT_TRUE(Validate(Command::MoveAbsolute(2, {6000, -6000, 3000, 0, 0, 0}), s, o).ok());
  EXPECT_TRUE(Validate(Command::MoveAbsolute(3, {0, 0, -3000, 0, 0, 0}), s, o).ok());
}

// Every coordinate, both directions: refused (not clipped), reason names the
// coordinate and the travel range.
TEST(StageValidate, EachAxisOutsideTravelIsRefusedWithReason) {
  const StageOptions o = Exact();
  const MotionState s = InitialState(o);
  for (int axis = 0; axis < kNumAxes; ++axis) {
    for (double sign : {-1.0, 1.0}) {
      const Range& r = o.limits.travel[axis];
      Vector6d v = Vector6d::Zero();
      v[axis] = sign > 0 ? r.max * 1.01 : r.min * 1.01;
      const Status st = Validate(Command::MoveAbsolute(7, Pose6::FromVector(v)), s, o);
      EXPECT_EQ(st.code(), StatusCode::kRefused) << AxisName(axis);
      EXPECT_TRUE(Contains(st.message(), AxisName(axis))) << st.message();
      EXPECT_TRUE(Contains(st.message(), "outside travel")) << st.message();
    }
  }
  const Status st = Validate(Command::MoveAbsolute(8, {7000, 0, 0, 0, 0, 0}), s, o);
  EXPECT_EQ(st.message(), "x_um target 7000 um outside travel [-6000 um, 6000 um]");
}

TEST(StageValidate, AngleReasonGivesDegrees) {
  const StageOptions o = Exact();
  const Status st =
      Validate(Command::MoveAbsolute(1, {0, 0, 0, 0, 0, 16 * kDegToRad}), InitialState(o), o);
  EXPECT_EQ(st.code(), StatusCode::kRefused);
  EXPECT_TRUE(Contains(st.message(), "rz_rad target")) << st.message();
  EXPECT_TRUE(Contains(st.message(), "(16 deg)")) << st.message();
  EXPECT_TRUE(Contains(st.message(), "15 deg")) << st.message();
}

TEST(StageValidate, JustOutsideByOneResolutionStepIsRefused) {
  const StageOptions o = Exact();
  const MotionState s = InitialState(o);
  EXPECT_TRUE(Validate(Command::MoveAbsolute(1, {6000.0, 0, 0, 0, 0, 0}), s, o).ok());
  EXPECT_EQ(Validate(Command::MoveAbsolute(1, {6000.001, 0, 0, 0, 0, 0}), s, o).code(), StatusCode::kRefused);
  // A raw target inside travel whose rounding to the 1 urad grid would step
  // past the limit is refused too (the limit here is off the grid on purpose).
  StageOptions off = o;
  off.limits.travel[3].max = 100.7e-6;
  EXPECT_TRUE(Validate(Command::MoveAbsolute(1, {0, 0, 0, 100.4e-6, 0, 0}), s, off).ok());
  EXPECT_EQ(Validate(Command::MoveAbsolute(1, {0, 0, 0, 100.6e-6, 0, 0}), s, off).code(), StatusCode::kRefused);
}

TEST(StageValidate, NaNAndInfAreInvalidInput) {
  const StageOptions o = Exact();
  const MotionState s = InitialState(o);
  for (int axis = 0; axis < kNumAxes; ++axis) {
    for (double bad : {kNaN, kInf, -kInf}) {
      Vector6d v = Vector6d::Zero();
      v[axis] = bad;
      const Status abs = Validate(Command::MoveAbsolute(1, Pose6::FromVector(v)), s, o);
      EXPECT_EQ(abs.code(), StatusCode::kInvalidInput) << AxisName(axis);
      EXPECT_TRUE(Contains(abs.message(), "not finite")) << abs.message();
      EXPECT_EQ(Validate(Command::MoveRelative(1, Pose6::FromVector(v)), s, o).code(),
                StatusCode::kInvalidInput);
      Twist6 w = Twist6::Zero();
      w[axis] = bad;
      const Status vel = Validate(Command::Velocity(1, w, 0.1), s, o);
      EXPECT_EQ(vel.code(), StatusCode::kInvalidInput);
      EXPECT_TRUE(Contains(vel.message(), "twist " + std::string(axis < 3 ? "v" : "w"))) << vel.message();
    }
  }
  EXPECT_EQ(Validate(Command::Velocity(1, Twist6::Zero(), kNaN), s, o).code(), StatusCode::kInvalidInput);
}

TEST(StageValidate, AbsurdMagnitudesAreInvalidInputNotMerelyOutOfTravel) {
  const StageOptions o = Exact();
  const MotionState s = InitialState(o);
  // 6 m: somebody passed nanometres or a garbage value.
  const Status big = Validate(Command::MoveAbsolute(1, {6e6, 0, 0, 0, 0, 0}), s, o);
  EXPECT_EQ(big.code(), StatusCode::kInvalidInput);
  EXPECT_TRUE(Contains(big.message(), "absurd")) << big.message();
  // 90 "radians": degrees passed as radians.
  const Status deg = Validate(Command::MoveAbsolute(1, {0, 0, 0, 0, 0, 90}), s, o);
  EXPECT_EQ(deg.code(), StatusCode::kInvalidInput);
  EXPECT_TRUE(Contains(deg.message(), "units are um and rad")) << deg.message();
  const Status fast = Validate(Command::Velocity(1, (Twist6() << 1e6, 0, 0, 0, 0, 0).finished(), 0.1), s, o);
  EXPECT_EQ(fast.code(), StatusCode::kInvalidInput);
  EXPECT_TRUE(Contains(fast.message(), "absurd")) << fast.message();
}

TEST(StageValidate, RelativeTargetIsCheckedAfterComposition) {
  const StageOptions o = Exact();
  MotionState s = InitialState(o);
  s.setpoint[0] = 5000;
  s.q[0] = 5000;
  EXPECT_TRUE(Validate(Command::MoveRelative(1, {1000, 0, 0, 0, 0, 0}), s, o).ok());
  const Status st = Validate(Command::MoveRelative(1, {1500, 0, 0, 0, 0, 0}), s, o);
  EXPECT_EQ(st.code(), StatusCode::kRefused);
  EXPECT_EQ(st.message(),
            "x_um target 6500 um (setpoint 5000 um + increment 1500 um) outside travel [-6000 um, 6000 um]");
}

TEST(StageValidate, VelocityTimeoutMustBeAWatchdog) {
  const StageOptions o = Exact();
  const MotionState s = InitialState(o);
  const Twist6 w = (Twist6() << 10, 0, 0, 0, 0, 0).finished();
  EXPECT_TRUE(Validate(Command::Velocity(1, w, 0.1), s, o).ok());
  for (double bad : {0.0, -1.0, 0.001, 60.0}) {
    const Status st = Validate(Command::Velocity(1, w, bad), s, o);
    EXPECT_EQ(st.code(), StatusCode::kInvalidInput) << bad;
    EXPECT_TRUE(Contains(st.message(), "watchdog")) << st.message();
  }
}

TEST(StageValidate, VelocityOverMaxSpeedIsRefused) {
  const StageOptions o = Exact();
  const MotionState s = InitialState(o);
  const double vmax = o.limits.max_linear_speed_um_s;
  EXPECT_TRUE(Validate(Command::Velocity(1, (Twist6() << 0, vmax, 0, 0, 0, 0).finished(), 0.01), s, o).ok());
  const Status st = Validate(Command::Velocity(1, (Twist6() << 0, vmax * 1.5, 0, 0, 0, 0).finished(), 0.01), s, o);
  EXPECT_EQ(st.code(), StatusCode::kRefused);
  EXPECT_TRUE(Contains(st.message(), "exceeds the max speed")) << st.message();
  const double wmax = o.limits.max_angular_speed_rad_s;
  EXPECT_EQ(Validate(Command::Velocity(1, (Twist6() << 0, 0, 0, 0, 0, 1.2 * wmax).finished(), 0.01), s, o).code(),
            StatusCode::kRefused);
}

// Near the limit a twist towards it is refused (it could leave travel before
// the watchdog stops it), the same twist away from it is accepted.
TEST(StageValidate, VelocityThatCouldLeaveTravelBeforeTheWatchdogIsRefused) {
  const StageOptions o = Exact();
  MotionState s = InitialState(o);
  s.q[2] = 2990;  // 10 um below the z limit
  s.setpoint = s.q;
  const Twist6 up = (Twist6() << 0, 0, 100, 0, 0, 0).finished();   // 100 um/s
  EXPECT_TRUE(Validate(Command::Velocity(1, up, 0.05), s, o).ok());  // 5 um + brake
  const Status st = Validate(Command::Velocity(1, up, 0.2), s, o);   // 20 um
  EXPECT_EQ(st.code(), StatusCode::kRefused);
  EXPECT_TRUE(Contains(st.message(), "velocity would leave travel: z_um")) << st.message();
  EXPECT_TRUE(Validate(Command::Velocity(1, -up, 0.2), s, o).ok());
}

TEST(StageValidate, StopIsAlwaysAcceptedEvenWithGarbageFields) {
  const StageOptions o = Exact();
  Command stop = Command::Stop(3);
  stop.target.x_um = kNaN;
  stop.twist[0] = kInf;
  stop.timeout_s = -1;
  EXPECT_TRUE(Validate(stop, InitialState(o), o).ok());
  const MotionState fault = InjectFault(InitialState(o), o, "encoder lost").state;
  EXPECT_TRUE(Validate(stop, fault, o).ok());
}

TEST(StageValidate, FaultRefusesMotionUntilAStop) {
  const StageOptions o = Exact();
  const MotionState fault = InjectFault(InitialState(o), o, "encoder lost").state;
  const Status st = Validate(Command::MoveAbsolute(1, {1, 0, 0, 0, 0, 0}), fault, o);
  EXPECT_EQ(st.code(), StatusCode::kRefused);
  EXPECT_TRUE(Contains(st.message(), "encoder lost")) << st.message();
  const MotionState cleared = StopMotion(fault, o, "ack").state;
  EXPECT_EQ(cleared.Phase(), MotionPhase::kSettled);
  EXPECT_TRUE(cleared.fault.empty());
  EXPECT_TRUE(Validate(Command::MoveAbsolute(1, {1, 0, 0, 0, 0, 0}), cleared, o).ok());
}

TEST(StageValidate, RefusedApplyLeavesTheStateUnchanged) {
  const StageOptions o = Exact();
  const MotionState s = InitialState(o);
  const Transition t = Apply(Command::MoveAbsolute(9, {0, 0, 4000, 0, 0, 0}), s, o);
  EXPECT_FALSE(t.status.ok());
  EXPECT_TRUE(t.events.empty());
  EXPECT_EQ(t.state.segment, Segment::kIdle);
  EXPECT_EQ(t.state.q, s.q);
  EXPECT_EQ(t.state.last_command_id, 0u);
}

TEST(StageOptions, InvalidOptionsAreRejectedWithAReason) {
  std::string why;
  StageOptions o;
  o.limits.max_linear_speed_um_s = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_TRUE(Contains(why, "speed")) << why;
  o = StageOptions();
  o.limits.travel[0] = {10, -10};
  EXPECT_FALSE(o.IsValid(&why));
  o = StageOptions();
  o.initial_pose.z_um = 5000;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_TRUE(Contains(why, "initial_pose")) << why;
  o = StageOptions();
  o.settle_time_s = kNaN;
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(StageOptions, ReadFromYamlConvertsDegreesAndRejectsUnknownKeys) {
  const StageOptions o = ReadStageOptions(YAML::Load(
      "travel: {rz_deg: [-10, 10]}\nmax_angular_speed_deg_s: 5\nresolution_urad: 2\n"
      "time_mode: realtime\ninitial_pose: [1, 2, 3, 0, 0, 1]\npivot_um: [0, 0, 500]\n"));
  EXPECT_NEAR(o.limits.travel[5].max, 10 * kDegToRad, 1e-15);
  EXPECT_NEAR(o.limits.max_angular_speed_rad_s, 5 * kDegToRad, 1e-15);
  EXPECT_NEAR(o.resolution_rad, 2e-6, 1e-18);
  EXPECT_EQ(o.time_mode, TimeMode::kRealTime);
  EXPECT_NEAR(o.initial_pose.rz_rad, kDegToRad, 1e-15);
  EXPECT_DOUBLE_EQ(o.pivot_um.z(), 500);
  EXPECT_THROW(ReadStageOptions(YAML::Load("max_speed: 3\n")), InputError);
  EXPECT_THROW(ReadStageOptions(YAML::Load("time_mode: slow\n")), InputError);
  EXPECT_THROW(ReadStageOptions(YAML::Load("initial_pose: [1, 2]\n")), InputError);
  EXPECT_THROW(ReadStageOptions(YAML::Load("settle_time_s: -1\n")), InputError);
  EXPECT_THROW(ReadStageOptions(YAML::Load("travel: {x_mm: [-1, 1]}\n")), InputError);
}

}  // namespace
}  // namespace semvs::stage
