// The positioning loop against a scripted fake PositionIo (the hardware
// boundary): a kinematic world where G peaks at a known z and the "servo"
// returns the twist that undoes the in-plane error. Step and continuous
// runs, abort, a lost service, divergence, the iteration limit; and the
// pure helpers.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "semvs/stage/motion.h"
#include "semvs/supervisor/position_loop.h"

namespace semvs::supervisor {
namespace {

class FakeIo : public PositionIo {
 public:
  Vector6d pose = Vector6d::Zero();   // stage coordinates; the goal is 0
  double z_peak_um = 1.5;             // where G peaks
  double dof_um = 50;
  double servo_sign = -1;             // -1: the twist undoes the error; +1: it pushes away
  double scan_s = 0.1, compute_s = 0.02;
  bool dofs_pending = false;
  // Scripts: fail the n-th Acquire / abort at the n-th Check (-1: never).
  int lose_servo_at = -1, abort_at = -1;
  // A detector gain step at this Acquire (-1: none): the frames' mean grey
  // level and G (per unit variance, not invariant to it) both jump.
  int gain_step_at = -1;
  double gain_step_g = 1.1, gain_step_mean = 1.08;

  int acquires = 0, checks = 0, moves = 0, velocities = 0, stops = 0;
  std::vector<bool> coarse_calls;
  std::vector<std::string> phases;
  Twist6 velocity = Twist6::Zero();
  double velocity_deadline_s = 0;
  double t_s = 0;
  double frame_age_s = 0.004;  // frame published → the analyses in

  double G(double z) const { return 1000.0 / (1.0 + std::pow((z - z_peak_um) / dof_um, 2)); }

  Result<Acquired> Acquire(const AcquireRequest& req) override {
    if (acquires++ == lose_servo_at) return Failed("required service 'servo' disappeared");
    Acquired a;
    a.frame_seq = static_cast<uint64_t>(acquires);
    const bool stepped = gain_step_at >= 0 && acquires > gain_step_at;
    a.image = cv::Mat(8, 8, CV_8UC1, cv::Scalar(stepped ? 100 * gain_step_mean : 100));
    a.stage_pose = Pose6::FromVector(pose);
    Advance(scan_s);
    a.frame_stamp_s = t_s;  // published as the scan ends
    Advance(frame_age_s);   // the transport and the analyses
    a.g_ok = true;
    a.g = G(a.stage_pose->z_um) * (stepped ? gain_step_g : 1.0);
    if (req.with_servo) {
      Vector6d e = a.stage_pose->AsVector();
      e[2] = 0;
      a.servo.ok = true;
      a.servo.twist = servo_sign * e;
      a.servo.period_s = 1.0;
      a.servo.dofs_pending = dofs_pending;
      a.servo.error_mean_abs = 0.5 + 3 * (std::abs(e[0]) + std::abs(e[1])) + 3000 * e.tail<3>().cwiseAbs().sum();
    }
    return a;
  }
  Result<Pose6> MoveRelative(const Pose6& delta) override {
    ++moves;
    pose += delta.AsVector();
    Advance(0.05);
    return Pose6::FromVector(pose);
  }
  Status SendVelocity(const Twist6& twist, double watchdog_s) override {
    ++velocities;
    Advance(compute_s);
    velocity = twist;
    velocity_deadline_s = t_s + watchdog_s;
    return Status::Ok();
  }
  Result<Pose6> StagePose() override { return Pose6::FromVector(pose); }
  StopReport StopStage(const std::string&) override {
    ++stops;
    velocity.setZero();
    return {1.0, Pose6::FromVector(pose)};
  }
  Status SetServoCoarse(bool on) override {
    coarse_calls.push_back(on);
    return Status::Ok();
  }
  Status StartTracking() override { return Status::Ok(); }
  void Publish(const LoopStatus& s) override { phases.push_back(s.phase); }
  Status Check() override {
    if (checks++ == abort_at) return Status(StatusCode::kCancelled, "aborted by request");
    return Status::Ok();
  }
  double NowS() override { return t_s; }

 private:
  void Advance(double dt) {
    if (t_s >= velocity_deadline_s) velocity.setZero();  // the stage's watchdog
    pose += stage::CoordRatesFromTwist(velocity, pose) * dt;
    t_s += dt;
  }
};

Teach FakeTeach(const FakeIo& io) {
  Teach t;
  t.g_desired = io.G(0);
  t.depth_of_field_um = io.dof_um;
  t.goal_pose = Pose6{};
  t.desired = cv::Mat(8, 8, CV_8UC1, cv::Scalar(100));
  return t;
}

const Pose6 kStart{3, -2, 20, 0, 0, 1.0 * kDegToRad};

TEST(PositionLoop, StepModeConvergesThroughTheThreeStages) {
  FakeIo io;
  PositionOptions o;
  o.start_offset = kStart;
  o.coarse = true;
  auto r = RunPosition(io, o, FakeTeach(io));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->converged) << ToString(r->outcome);
  ASSERT_GE(r->stages.size(), 4u);
  EXPECT_EQ(r->stages[0].stage, Stage::kDepth);
  EXPECT_EQ(r->stages[1].stage, Stage::kInPlane);
  EXPECT_EQ(r->stages[2].stage, Stage::kAll);
  EXPECT_EQ(r->stages.back().stage, Stage::kConverged);
  // The start move plus one move per iteration but the last; no velocity.
  EXPECT_EQ(io.moves, 1 + r->iterations - 1);
  EXPECT_EQ(io.velocities, 0);
  EXPECT_EQ(io.stops, 0);
  // Coarse off for the depth stage, then the request's setting.
  ASSERT_EQ(io.coarse_calls.size(), 2u);
  EXPECT_FALSE(io.coarse_calls[0]);
  EXPECT_TRUE(io.coarse_calls[1]);
  EXPECT_EQ(io.phases.front(), "move-to-start");
  // Every iteration but the last sent a command: frame → command is the
  // frame's age when the move went out (the io's clock).
  for (size_t i = 0; i + 1 < r->history.size(); ++i)
    EXPECT_NEAR(r->history[i].frame_to_command_ms, 4.0, 1e-6) << "iteration " << i;
  EXPECT_LT(r->history.back().frame_to_command_ms, 0) << "the converged frame sends no command";
  ASSERT_TRUE(r->final_error.has_value());
  EXPECT_LT(std::abs(r->final_error->x_um), 0.05);
  EXPECT_LT(std::abs(r->final_error->rz_rad), 1e-4);
  EXPECT_LT(std::abs(r->final_error->z_um - io.z_peak_um), 2.0);  // no peak offset taught: z at the G peak
  EXPECT_EQ(static_cast<int>(r->history.size()), r->iterations);
}

TEST(PositionLoop, ContinuousModeStreamsVelocitiesAndStopsAtTheEnd) {
  FakeIo io;
  PositionOptions o;
  o.mode = Mode::kContinuous;
  o.start_offset = kStart;
  auto r = RunPosition(io, o, FakeTeach(io));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->converged) << ToString(r->outcome);
  EXPECT_EQ(io.moves, 1);  // the start offset only
  EXPECT_EQ(io.velocities, r->iterations - 1);
  EXPECT_EQ(io.stops, 1);  // at the end, to rest
  // The measured period: scan + compute of the fake.
  EXPECT_NEAR(r->period_s, io.scan_s + io.compute_s, 0.01);
  ASSERT_TRUE(r->final_error.has_value());
  EXPECT_LT(std::abs(r->final_error->x_um), 0.1);
  EXPECT_LT(std::abs(r->final_error->z_um - io.z_peak_um), 3.0);
}

TEST(PositionLoop, AbortStopsTheStageAndSaysCancelled) {
  FakeIo io;
  io.abort_at = 5;
  PositionOptions o;
  o.mode = Mode::kContinuous;
  auto r = RunPosition(io, o, FakeTeach(io));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
  EXPECT_NE(r.status().message().find("stage stopped in"), std::string::npos) << r.status().message();
  EXPECT_EQ(io.stops, 1);
  EXPECT_TRUE(io.velocity.isZero());
}

TEST(PositionLoop, ALostServiceStopsTheStageAndNamesIt) {
  FakeIo io;
  io.lose_servo_at = 4;
  auto r = RunPosition(io, PositionOptions{}, FakeTeach(io));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailed);
  EXPECT_NE(r.status().message().find("'servo' disappeared"), std::string::npos) << r.status().message();
  EXPECT_EQ(io.stops, 1);
  EXPECT_EQ(io.acquires, 5);  // nothing after the failed acquisition
}

TEST(PositionLoop, AServoThatPushesAwayIsDeclaredDiverged) {
  FakeIo io;
  io.servo_sign = +0.3;
  PositionOptions o;
  o.start_offset = Pose6{1, 0, 5, 0, 0, 0};
  auto r = RunPosition(io, o, FakeTeach(io));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->converged);
  EXPECT_EQ(r->outcome, Stage::kDiverged);
  EXPECT_LT(r->iterations, o.hybrid.max_iterations);
}

TEST(PositionLoop, TheIterationLimitEndsTheRun) {
  FakeIo io;
  PositionOptions o;
  o.start_offset = kStart;
  o.hybrid.max_iterations = 6;
  auto r = RunPosition(io, o, FakeTeach(io));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_FALSE(r->converged);
  EXPECT_EQ(r->outcome, Stage::kLimit);
  EXPECT_EQ(r->iterations, 6);
  EXPECT_EQ(io.acquires, 6);
}

TEST(PositionLoop, PendingDofsReachTheLaw) {
  FakeIo io;
  io.dofs_pending = true;
  Acquired a = *io.Acquire({});
  const Observation obs = MakeObservation(a, FakeTeach(io), {});
  EXPECT_TRUE(obs.dofs_pending);
  EXPECT_DOUBLE_EQ(obs.period_s, 1.0);
}

TEST(PositionLoop, MeasureGPeakFindsThePeakAndReturnsToTheGoal) {
  FakeIo io;
  io.z_peak_um = 4;
  auto p = MeasureGPeak(io, io.dof_um);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  ASSERT_TRUE(p->measured) << p->why;
  EXPECT_NEAR(p->offset_um, 4, 0.5);
  EXPECT_NEAR(io.pose[2], 0, 1e-9);
  EXPECT_EQ(io.acquires, 10);
}

TEST(PositionLoop, MeasureGPeakTakesTheSweepAgainAfterABrightnessStep) {
  // A 10 % G step on the 7th of 10 frames (z = +h): one sweep alone puts the
  // peak far off; the step is seen in the frame means and the sweep repeated.
  FakeIo io;
  io.z_peak_um = 4;
  io.gain_step_at = 7;
  GPeakOptions one;
  one.attempts = 1;
  auto biased = MeasureGPeak(io, io.dof_um, one);
  ASSERT_TRUE(biased.ok() && biased->measured);
  EXPECT_GT(std::abs(biased->offset_um - 4), 2.0) << "the fake's step should bias a single sweep";
  EXPECT_NEAR(biased->brightness_change, 0.08, 0.01);

  FakeIo again;
  again.z_peak_um = 4;
  again.gain_step_at = 7;
  auto p = MeasureGPeak(again, again.dof_um);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  ASSERT_TRUE(p->measured) << p->why;
  EXPECT_EQ(p->sweeps, 2);
  EXPECT_LT(p->brightness_change, 1e-9);
  EXPECT_NEAR(p->offset_um, 4, 0.5);
  EXPECT_EQ(again.acquires, 20);
  EXPECT_NEAR(again.pose[2], 0, 1e-9);
}

TEST(PositionLoop, MeasureGPeakRefusesBadOptions) {
  FakeIo io;
  GPeakOptions o;
  o.max_brightness_change = 0;
  EXPECT_EQ(MeasureGPeak(io, io.dof_um, o).status().code(), StatusCode::kInvalidInput);
  o = {};
  o.attempts = 0;
  EXPECT_EQ(MeasureGPeak(io, io.dof_um, o).status().code(), StatusCode::kInvalidInput);
  EXPECT_EQ(io.moves, 0);
}

TEST(PositionLoop, MeasureGPeakFailsOnAnAbort) {
  FakeIo io;
  io.lose_servo_at = 3;
  io.abort_at = 0;  // the Check after the failed acquisition
  auto p = MeasureGPeak(io, io.dof_um);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), StatusCode::kCancelled);
}

TEST(PositionLoop, MeasureGPeakToleratesAnUnmeasurableG) {
  FakeIo io;
  io.lose_servo_at = 3;  // an unanswered frame, no abort: G not measured
  auto p = MeasureGPeak(io, io.dof_um);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_FALSE(p->measured);
  EXPECT_NEAR(io.pose[2], 0, 1e-9);  // back at the goal
}

TEST(PositionLoopHelpers, RateLimitKeepsTheDirection) {
  Vector6d max;
  max << 10, 10, 10, 0.1, 0.1, 0.1;
  Vector6d q;
  q << 40, 5, 0, 0, 0, 0.05;
  const double s = RateLimitScale(q, max);
  EXPECT_DOUBLE_EQ(s, 0.25);
  q << 1, 1, 1, 0.01, 0, 0;
  EXPECT_DOUBLE_EQ(RateLimitScale(q, max), 1.0);
  q << 0, 0, 0, 0, 0, -0.4;
  EXPECT_DOUBLE_EQ(RateLimitScale(q, max), 0.25);
}

TEST(PositionLoopHelpers, ContinuousVelocityAimsAtFramePlusStepFromTheStageNow) {
  PositionOptions o;
  const Pose6 frame{10, 0, 0, 0, 0, 0};
  const Pose6 now{11, 0, 0, 0, 0, 0};  // the stage moved 1 µm since the frame
  Vector6d step = Vector6d::Zero();
  step[0] = 2;
  auto v = ContinuousVelocity(frame, now, step, 0.5, o);
  EXPECT_NEAR(v.coord_rates[0], (10 + 2 - 11) / 0.5, 1e-12);
  EXPECT_NEAR(v.twist[0], 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(v.watchdog_s, 1.5);
  o.latency_compensation = false;
  v = ContinuousVelocity(frame, now, step, 0.5, o);
  EXPECT_NEAR(v.coord_rates[0], 4.0, 1e-12);
  // Over the limit: scaled, direction kept; the watchdog clamped.
  o.max_rates[0] = 1;
  step << 4, 2, 0, 0, 0, 0;
  v = ContinuousVelocity(frame, now, step, 10, o);
  EXPECT_DOUBLE_EQ(v.scale, 1.0);  // uncompensated: (0.4, 0.2) um/s asked, within the limit
  v = ContinuousVelocity(frame, now, step, 0.5, o);
  EXPECT_NEAR(v.scale, 1.0 / 8, 1e-12);  // (8, 4) um/s asked, x limited to 1
  EXPECT_NEAR(v.coord_rates[0], 1.0, 1e-12);
  EXPECT_NEAR(v.coord_rates[1], 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(v.watchdog_s, 1.5);
  v = ContinuousVelocity(frame, now, step, 100, o);
  EXPECT_DOUBLE_EQ(v.watchdog_s, o.max_watchdog_s);
}

TEST(PositionLoopHelpers, PoseLawReplacesTheTwistOutsideTheDepthStage) {
  Acquired a;
  a.g_ok = true;
  a.g = 5;
  a.servo.ok = true;
  a.servo.twist << 1, 1, 0, 0, 0, 0;
  a.servo.period_s = 0.25;
  a.track.ok = true;
  a.track.pose = Pose6{2, 0, 0, 0, 0, 0};
  Teach t;
  t.g_desired = 7;
  ObservationContext ctx;
  ctx.law = Law::kPose;
  ctx.goal_pose = Pose6{};
  ctx.pose_gain = 0.5;
  // Depth stage: the servo's twist, its period.
  Observation obs = MakeObservation(a, t, ctx);
  EXPECT_DOUBLE_EQ(obs.intensity_twist[0], 1);
  EXPECT_DOUBLE_EQ(obs.period_s, 0.25);
  EXPECT_DOUBLE_EQ(obs.g_desired, 7);
  // In-plane, not tracking yet: nothing to apply.
  ctx.stage = Stage::kInPlane;
  obs = MakeObservation(a, t, ctx);
  EXPECT_FALSE(obs.intensity_valid);
  EXPECT_TRUE(obs.intensity_twist.isZero());
  // Tracking: −gain × (estimate − goal), period 1 s.
  ctx.tracking = true;
  obs = MakeObservation(a, t, ctx);
  EXPECT_TRUE(obs.intensity_valid);
  EXPECT_DOUBLE_EQ(obs.intensity_twist[0], -1.0);
  EXPECT_DOUBLE_EQ(obs.period_s, 1.0);
  // A coarse servo step is taken as is.
  a.servo.phase = ServoPhase::kCoarse;
  obs = MakeObservation(a, t, ctx);
  EXPECT_DOUBLE_EQ(obs.intensity_twist[0], 1);
  // A missing G is zero, a failed servo gives no twist.
  a.g_ok = false;
  a.servo.ok = false;
  ctx.law = Law::kHybrid;
  obs = MakeObservation(a, t, ctx);
  EXPECT_DOUBLE_EQ(obs.g, 0);
  EXPECT_FALSE(obs.intensity_valid);
  EXPECT_TRUE(obs.intensity_twist.isZero());
}

TEST(PositionLoopHelpers, BadOptionsAreRefused) {
  PositionOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.max_rates[4] = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.velocity_timeout_periods = 0.5;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.min_watchdog_s = 10;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.pose_gain = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.start_offset = Pose6{std::nan(""), 0, 0, 0, 0, 0};
  EXPECT_FALSE(o.IsValid(&why));
  FakeIo io;
  Teach t = FakeTeach(io);
  t.depth_of_field_um = 0;  // no column: refused before anything moves
  EXPECT_FALSE(RunPosition(io, PositionOptions{}, t).ok());
  EXPECT_EQ(io.moves + io.velocities + static_cast<int>(io.coarse_calls.size()), 0);
  o = {};
  o.law = Law::kPose;
  t = FakeTeach(io);
  t.goal_pose.reset();
  EXPECT_FALSE(RunPosition(io, o, t).ok());
}

}  // namespace
}  // namespace semvs::supervisor
