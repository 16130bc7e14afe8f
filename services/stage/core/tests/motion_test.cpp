// Motion model: profiles respect speed and acceleration, settling, watchdog,
// stop, relative composition, quantisation, twist conversion.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "semvs/stage/motion.h"

namespace semvs::stage {
namespace {

StageOptions Exact() {
  StageOptions o;
  o.repeatability_um = 0;
  o.repeatability_rad = 0;
  return o;
}

Coords C(double x, double y, double z, double rx, double ry, double rz) {
  return (Coords() << x, y, z, rx, ry, rz).finished();
}

// Applies an accepted command (fails the test otherwise).
MotionState Accept(const Command& cmd, const MotionState& s, const StageOptions& o,
                   std::vector<CommandEvent>* events = nullptr, const Coords& err = Coords::Zero()) {
  Transition t = Apply(cmd, s, o, err);
  EXPECT_TRUE(t.status.ok()) << t.status.ToString();
  if (events) events->insert(events->end(), t.events.begin(), t.events.end());
  return t.state;
}

// Steps with dt until settled (or max_s), collecting events.
MotionState RunUntilSettled(MotionState s, const StageOptions& o, double dt, double max_s,
                            std::vector<CommandEvent>* events = nullptr) {
  const double t_end = s.time_s + max_s;
  while (s.time_s < t_end) {
    Advanced a = Advance(s, dt, o);
    s = a.state;
    if (events) events->insert(events->end(), a.events.begin(), a.events.end());
    if (s.Phase() == MotionPhase::kSettled) break;
  }
  return s;
}

// Samples a profile and checks every axis' speed and acceleration by finite
// differences (central, step h) against the limits.
void ExpectWithinLimits(const LineProfile& p, const Limits& l, double h) {
  double worst_v = 0, worst_a = 0;
  for (double t = h; t < p.duration_s - h; t += h) {
    const Coords q0 = p.PositionAt(t - h), q1 = p.PositionAt(t), q2 = p.PositionAt(t + h);
    for (int i = 0; i < kNumAxes; ++i) {
      const double v = (q2[i] - q0[i]) / (2 * h);
      const double a = (q2[i] - 2 * q1[i] + q0[i]) / (h * h);
      worst_v = std::max(worst_v, std::abs(v) / l.MaxSpeed(i));
      worst_a = std::max(worst_a, std::abs(a) / l.MaxAccel(i));
    }
  }
  EXPECT_LE(worst_v, 1.0 + 1e-6);
  EXPECT_LE(worst_a, 1.0 + 1e-3);  // a finite difference across a profile corner under-reads, never over
  // And the limits are used: a time-optimal profile reaches one of them.
  EXPECT_GT(std::max(worst_v, worst_a), 0.95);
}

TEST(StageProfile, LongSingleAxisMoveIsATrapezoidWithTheAnalyticDuration) {
  const Limits l;  // 2000 um/s, 20000 um/s^2
  const LineProfile p = PlanLine(Coords::Zero(), C(6000, 0, 0, 0, 0, 0), l);
  // t_a = v/a = 0.1 s covering 100 um each way; cruise 5800 um at 2000 um/s = 2.9 s.
  EXPECT_NEAR(p.t_accel_s, 0.1, 1e-12);
  EXPECT_NEAR(p.t_cruise_s, 2.9, 1e-12);
  EXPECT_NEAR(p.duration_s, 3.1, 1e-12);
  EXPECT_NEAR(p.RateAt(1.5)[0], 2000, 1e-9);
  EXPECT_EQ(p.PositionAt(p.duration_s), p.goal);
  ExpectWithinLimits(p, l, 1e-3);
}

TEST(StageProfile, ShortMoveIsATriangleThatNeverReachesMaxSpeed) {
  const Limits l;
  const LineProfile p = PlanLine(Coords::Zero(), C(50, 0, 0, 0, 0, 0), l);
  // 0.5 a t^2 = 25 um -> t = sqrt(2.5e-3) s; peak a t = 1000 um/s < 2000.
  EXPECT_DOUBLE_EQ(p.t_cruise_s, 0);
  EXPECT_NEAR(p.t_accel_s, std::sqrt(2.5e-3), 1e-12);
  EXPECT_NEAR(p.RateAt(p.t_accel_s)[0], 1000, 1e-6);
  ExpectWithinLimits(p, l, 1e-5);
}

TEST(StageProfile, MultiAxisMoveIsSynchronisedAndEachAxisWithinItsLimits) {
  const Limits l;
  const Coords start = C(-1000, 200, 10, 0.01, -0.02, 0);
  const Coords goal = C(3000, -500, 1500, -0.05, 0.1, 0.2);
  const LineProfile p = PlanLine(start, goal, l);
  ExpectWithinLimits(p, l, 1e-4);
  // Straight line: every axis at the same fraction of its way at all times.
  for (double t : {0.1, 0.5, 1.0, p.duration_s * 0.9}) {
    const Coords f = (p.PositionAt(t) - start).cwiseQuotient(goal - start);
    EXPECT_NEAR(f.maxCoeff() - f.minCoeff(), 0, 1e-12) << t;
  }
}

TEST(StageProfile, ZeroLengthMoveTakesNoTime) {
  const LineProfile p = PlanLine(C(1, 2, 3, 0, 0, 0), C(1, 2, 3, 0, 0, 0), Limits());
  EXPECT_DOUBLE_EQ(p.duration_s, 0);
  EXPECT_EQ(p.PositionAt(0), p.goal);
}

TEST(StageMotion, AdvanceIsExactWhateverTheStep) {
  const StageOptions o = Exact();
  const MotionState s = Accept(Command::MoveAbsolute(1, {2500, -700, 100, 0.02, 0, -0.1}), InitialState(o), o);
  MotionState fine = s;
  for (int k = 0; k < 1000; ++k) fine = Advance(fine, 1e-3, o).state;
  const MotionState coarse = Advance(s, 1.0, o).state;
  EXPECT_NEAR((fine.q - coarse.q).norm(), 0, 1e-9);
  EXPECT_NEAR((fine.qdot - coarse.qdot).norm(), 0, 1e-9);
  EXPECT_EQ(fine.segment, coarse.segment);
}

TEST(StageMotion, MoveIsReportedMovingThenSettlingThenSettledAtTheTarget) {
  StageOptions o = Exact();
  o.settle_time_s = 0.05;
  const Pose6 target{120, -40, 15, 0, 0, 0.01};
  std::vector<CommandEvent> events;
  MotionState s = Accept(Command::MoveAbsolute(5, target), InitialState(o), o, &events);
  EXPECT_TRUE(events.empty());
  EXPECT_EQ(s.Phase(), MotionPhase::kMoving);
  EXPECT_EQ(s.last_command_id, 5u);
  const double T = s.line.duration_s;
  ASSERT_GT(T, 0);
  s = Advance(s, T * 0.5, o).state;
  EXPECT_EQ(s.Phase(), MotionPhase::kMoving);
  Advanced a = Advance(s, T * 0.5 + 0.01, o);  // profile over, settling
  EXPECT_EQ(a.state.Phase(), MotionPhase::kSettling);
  EXPECT_TRUE(a.events.empty());
  EXPECT_EQ(a.state.q, Quantise(ToCoords(target), o));
  EXPECT_TRUE(a.state.qdot.isZero(0.0));
  a = Advance(a.state, 0.039, o);
  EXPECT_EQ(a.state.Phase(), MotionPhase::kSettling);  // 0.049 s of 0.05
  a = Advance(a.state, 0.002, o);
  EXPECT_EQ(a.state.Phase(), MotionPhase::kSettled);
  ASSERT_EQ(a.events.size(), 1u);
  EXPECT_EQ(a.events[0].kind, EventKind::kDone);
  EXPECT_EQ(a.events[0].command_id, 5u);
  EXPECT_NEAR(a.events[0].pose.x_um, 120, 1e-12);
  // Settled means nothing more happens.
  const Advanced later = Advance(a.state, 10, o);
  EXPECT_TRUE(later.events.empty());
  EXPECT_EQ(later.state.q, a.state.q);
}

TEST(StageMotion, ExactEndOfSettleIsSettled) {
  StageOptions o = Exact();
  o.settle_time_s = 0.25;  // exact in binary
  MotionState s = Accept(Command::MoveAbsolute(1, {0, 0, 0, 0, 0, 0}), InitialState(o), o);  // zero-length
  const Advanced a = Advance(s, 0.25, o);
  EXPECT_EQ(a.state.Phase(), MotionPhase::kSettled);
  EXPECT_EQ(a.events.size(), 1u);
}

TEST(StageMotion, WatchdogStopsAVelocityMotionThatIsNotRenewed) {
  const StageOptions o = Exact();
  const double timeout = 0.1;
  const Twist6 w = (Twist6() << 500, 0, 0, 0, 0, 0).finished();
  std::vector<CommandEvent> events;
  MotionState s = Accept(Command::Velocity(11, w, timeout), InitialState(o), o, &events);
  s = Advance(s, 0.09, o).state;
  EXPECT_EQ(s.Phase(), MotionPhase::kMoving);
  EXPECT_NEAR(s.qdot[0], 500, 1e-9);  // ramp of 500/20000 = 25 ms is long over
  Advanced a = Advance(s, 0.02, o);   // crosses the deadline at 0.1 s
  ASSERT_EQ(a.events.size(), 1u);
  EXPECT_EQ(a.events[0].kind, EventKind::kAborted);
  EXPECT_EQ(a.events[0].command_id, 11u);
  EXPECT_NE(a.events[0].reason.find("watchdog"), std::string::npos) << a.events[0].reason;
  // Brake: 500 um/s at 10 x 20000 um/s^2 takes 2.5 ms and 0.625 um.
  EXPECT_NEAR(a.events[0].pose.x_um, 500 * (timeout - 0.5 * 0.025), 1e-3);
  s = RunUntilSettled(a.state, o, 1e-3, 1.0);
  EXPECT_EQ(s.Phase(), MotionPhase::kSettled);
  const double stop_x = s.q[0];
  EXPECT_NEAR(stop_x, 500 * (timeout - 0.5 * 0.025) + 0.625, 2e-3);
  EXPECT_EQ(Advance(s, 5.0, o).state.q[0], stop_x);
}

TEST(StageMotion, RenewedVelocityKeepsMovingPastTheFirstDeadline) {
  const StageOptions o = Exact();
  const Twist6 w = (Twist6() << 0, 100, 0, 0, 0, 0).finished();
  MotionState s = Accept(Command::Velocity(1, w, 0.1), InitialState(o), o);
  std::vector<CommandEvent> events;
  for (uint64_t id = 2; id < 12; ++id) {  // renew every 50 ms for 0.5 s
    Advanced a = Advance(s, 0.05, o);
    events.insert(events.end(), a.events.begin(), a.events.end());
    s = Accept(Command::Velocity(id, w, 0.1), a.state, o, &events);
  }
  EXPECT_TRUE(events.empty());  // renewals are not aborts
  EXPECT_EQ(s.Phase(), MotionPhase::kMoving);
  EXPECT_NEAR(s.q[1], 100 * (0.5 - 0.5 * 100 / 20000.0), 1e-6);
  EXPECT_EQ(s.active.id, 11u);
}

TEST(StageMotion, ZeroTwistBringsTheStageToRestAndReportsDone) {
  const StageOptions o = Exact();
  MotionState s = Accept(Command::Velocity(1, (Twist6() << 100, 0, 0, 0, 0, 0).finished(), 0.5),
                         InitialState(o), o);
  s = Advance(s, 0.1, o).state;
  s = Accept(Command::Velocity(2, Twist6::Zero(), 0.5), s, o);
  std::vector<CommandEvent> events;
  s = RunUntilSettled(s, o, 1e-3, 1.0, &events);
  EXPECT_EQ(s.Phase(), MotionPhase::kSettled);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, EventKind::kDone);
  EXPECT_EQ(events[0].command_id, 2u);
}

TEST(StageMotion, VelocityRampRespectsAcceleration) {
  const StageOptions o = Exact();
  const Twist6 w = (Twist6() << 1000, -400, 0, 0, 0, 0.1).finished();
  MotionState s = Accept(Command::Velocity(1, w, 1.0), InitialState(o), o);
  Coords prev = s.qdot;
  const double h = 1e-4;
  for (int k = 0; k < 800; ++k) {
    s = Advance(s, h, o).state;
    for (int i = 0; i < kNumAxes; ++i)
      EXPECT_LE(std::abs(s.qdot[i] - prev[i]) / h, o.limits.MaxAccel(i) * (1 + 1e-9)) << i;
    prev = s.qdot;
  }
  EXPECT_NEAR(s.qdot[0], 1000, 1e-9);
}

TEST(StageMotion, StopDuringAMoveBrakesHardAndAbortsIt) {
  const StageOptions o = Exact();
  MotionState s = Accept(Command::MoveAbsolute(3, {4000, 0, 0, 0, 0, 0}), InitialState(o), o);
  s = Advance(s, 1.0, o).state;  // cruising at 2000 um/s
  ASSERT_NEAR(s.qdot[0], 2000, 1e-9);
  const Coords rest = BrakeRestPoint(s, o.limits);
  const Transition t = StopMotion(s, o, "operator");
  ASSERT_EQ(t.events.size(), 1u);
  EXPECT_EQ(t.events[0].kind, EventKind::kAborted);
  EXPECT_EQ(t.events[0].reason, "stop: operator");
  // 2000 um/s at 200000 um/s^2: 10 ms, 10 um.
  EXPECT_NEAR(rest[0] - s.q[0], 10, 1e-9);
  const Advanced a = Advance(t.state, 0.0101, o);
  EXPECT_TRUE(a.state.qdot.isZero(0.0));
  EXPECT_NEAR(a.state.q[0], rest[0], 1e-3);
  EXPECT_EQ(a.state.setpoint, Quantise(rest, o));
  EXPECT_TRUE(a.events.empty());  // no "done" for an aborted move
  EXPECT_EQ(RunUntilSettled(a.state, o, 0.01, 1).Phase(), MotionPhase::kSettled);
}

TEST(StageMotion, StopCommandIsDoneWhenSettledAndAtOnceWhenAlreadyAtRest) {
  const StageOptions o = Exact();
  MotionState s = Accept(Command::Velocity(1, (Twist6() << 0, 300, 0, 0, 0, 0).finished(), 1.0), InitialState(o), o);
  s = Advance(s, 0.1, o).state;
  std::vector<CommandEvent> events;
  s = Accept(Command::Stop(2), s, o, &events);
  ASSERT_EQ(events.size(), 1u);  // the velocity command, aborted
  EXPECT_EQ(events[0].command_id, 1u);
  EXPECT_EQ(events[0].kind, EventKind::kAborted);
  EXPECT_EQ(s.last_command_id, 2u);
  events.clear();
  s = RunUntilSettled(s, o, 1e-3, 1.0, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].command_id, 2u);
  EXPECT_EQ(events[0].kind, EventKind::kDone);
  const Transition again = Apply(Command::Stop(3), s, o);  // settled already
  ASSERT_EQ(again.events.size(), 1u);
  EXPECT_EQ(again.events[0].command_id, 3u);
  EXPECT_EQ(again.events[0].kind, EventKind::kDone);
}

TEST(StageMotion, NewMoveWhileMovingSupersedesTheOldOneAndArrives) {
  const StageOptions o = Exact();
  MotionState s = Accept(Command::MoveAbsolute(1, {3000, 0, 0, 0, 0, 0}), InitialState(o), o);
  s = Advance(s, 0.5, o).state;
  std::vector<CommandEvent> events;
  s = Accept(Command::MoveAbsolute(2, {-100, 50, 0, 0, 0, 0}), s, o, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].command_id, 1u);
  EXPECT_EQ(events[0].kind, EventKind::kAborted);
  EXPECT_NE(events[0].reason.find("superseded by command 2"), std::string::npos);
  events.clear();
  s = RunUntilSettled(s, o, 0.01, 10, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].command_id, 2u);
  EXPECT_EQ(events[0].kind, EventKind::kDone);
  EXPECT_EQ(s.q, Quantise(C(-100, 50, 0, 0, 0, 0), o));
}

TEST(StageMotion, RelativeMovesComposeOnTheSetpointWithoutAccumulatingErrors) {
  StageOptions o;
  o.repeatability_um = 0.005;
  const Coords err = C(0.004, -0.003, 0.002, 1e-6, 0, 0);
  MotionState s = InitialState(o);
  s = Accept(Command::MoveRelative(1, {10, 0, 0, 0, 0, 0}), s, o, nullptr, err);
  s = RunUntilSettled(s, o, 0.01, 10);
  EXPECT_EQ(s.q, Quantise(C(10, 0, 0, 0, 0, 0) + err, o));  // landed with the error...
  s = Accept(Command::MoveRelative(2, {0, 5, 0, 0, 0, 0.001}), s, o, nullptr, err);
  // ...the second relative move is taken from the nominal setpoint, not the landing.
  EXPECT_EQ(s.setpoint, Quantise(C(10, 5, 0, 0, 0, 0.001), o));
  // Issued mid-motion, a third composes onto the target in progress.
  s = Advance(s, 0.001, o).state;
  s = Accept(Command::MoveRelative(3, {-2, 0, 1, 0, 0, 0}), s, o);
  s = RunUntilSettled(s, o, 0.01, 10);
  EXPECT_EQ(s.q, Quantise(C(8, 5, 1, 0, 0, 0.001), o));
}

TEST(StageMotion, RelativeDuringVelocityIsTakenFromTheBrakeRestPoint) {
  const StageOptions o = Exact();
  MotionState s = Accept(Command::Velocity(1, (Twist6() << 200, 0, 0, 0, 0, 0).finished(), 1.0),
                         InitialState(o), o);
  s = Advance(s, 0.2, o).state;
  const Coords rest = Quantise(BrakeRestPoint(s, o.limits), o);
  s = Accept(Command::MoveRelative(2, {1, 0, 0, 0, 0, 0}), s, o);
  s = RunUntilSettled(s, o, 0.01, 10);
  EXPECT_NEAR(s.q[0], rest[0] + 1, 1e-9);
}

TEST(StageMotion, TargetsAndReportedPosesAreQuantisedToTheResolution) {
  const StageOptions o = Exact();
  MotionState s = Accept(Command::MoveAbsolute(1, {1.23456789, -0.0004, 2.0006, 1.2345678e-3, 0, 0}),
                         InitialState(o), o);
  // Mid-motion the reported pose lies on the 1 nm / 1 urad grid.
  s = Advance(s, 0.003, o).state;
  const StageStatus mid = StatusOf(s, o);
  const Vector6d p = mid.pose.AsVector();
  for (int i = 0; i < kNumAxes; ++i) {
    const double steps = p[i] / o.Resolution(i);
    EXPECT_NEAR(steps, std::round(steps), 1e-6) << i;
  }
  s = RunUntilSettled(s, o, 0.01, 10);
  EXPECT_NEAR(s.q[0], 1.235, 1e-12);
  EXPECT_NEAR(s.q[1], 0.0, 1e-12);
  EXPECT_NEAR(s.q[2], 2.001, 1e-12);
  EXPECT_NEAR(s.q[3], 1.235e-3, 1e-15);
}

TEST(StageMotion, MoveFromRestAfterVelocityMotionBrakesThenRunsTheLine) {
  const StageOptions o = Exact();
  MotionState s = Accept(Command::Velocity(1, (Twist6() << 0, 0, 300, 0, 0, 0).finished(), 2.0),
                         InitialState(o), o);
  s = Advance(s, 0.3, o).state;
  std::vector<CommandEvent> events;
  s = Accept(Command::MoveAbsolute(2, {0, 0, 0, 0, 0, 0}), s, o, &events);
  ASSERT_EQ(events.size(), 1u);  // the velocity command ends as aborted (superseded)
  EXPECT_EQ(events[0].command_id, 1u);
  EXPECT_EQ(s.segment, Segment::kRamp);
  ASSERT_TRUE(s.pending_goal.has_value());
  events.clear();
  s = RunUntilSettled(s, o, 0.005, 5, &events);
  EXPECT_TRUE(s.q.isZero(1e-12));
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, EventKind::kDone);
}

TEST(StageMotion, AcceptedVelocityCommandsNeverLeaveTravel) {
  // Random twists near the z and rz limits, renewed or abandoned at random:
  // Validate's envelope must keep every reachable pose inside travel (the
  // model faults, which this test catches, if it does not).
  const StageOptions o = Exact();
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  MotionState s = InitialState(o);
  s.q = C(5990, -5990, 2990, 0, 0, 15 * kDegToRad - 1e-3);
  s.setpoint = s.q;
  int accepted = 0, refused = 0;
  for (int k = 0; k < 3000; ++k) {
    const Twist6 w = (Twist6() << 200 * u(rng), 200 * u(rng), 200 * u(rng), 0, 0, 0.02 * u(rng)).finished();
    const double timeout = 0.005 + 0.2 * (u(rng) + 1) / 2;
    const Transition t = Apply(Command::Velocity(k + 1, w, timeout), s, o);
    (t.status.ok() ? accepted : refused)++;
    s = Advance(t.status.ok() ? t.state : s, 0.02 * (u(rng) + 1), o).state;
    ASSERT_NE(s.Phase(), MotionPhase::kFault) << s.fault;
    for (int i = 0; i < kNumAxes; ++i) ASSERT_TRUE(o.limits.travel[i].Contains(s.q[i])) << i;
  }
  EXPECT_GT(accepted, 100);
  EXPECT_GT(refused, 50);  // both branches exercised (94 refusals with the ramp-aware envelope)
}

TEST(StageMotion, ZeroVelocityIsAcceptedAtSpeedNearTravel) {
  // Stopping must never be refused for the speed it stops: the envelope of a
  // zero command is the ramp-down only (the old bound held v0 for the whole
  // watchdog and refused it).
  const StageOptions o = Exact();
  MotionState s = InitialState(o);
  s.q = C(0, 0, 0, -7.5 * kDegToRad, 0, 0);
  s.setpoint = s.q;
  const Twist6 w = (Twist6() << 0, 0, 0, -4 * kDegToRad, 0, 0).finished();
  Transition t = Apply(Command::Velocity(1, w, 0.05), s, o);
  ASSERT_TRUE(t.status.ok()) << t.status.ToString();
  s = Advance(t.state, 0.1, o).state;  // ramped up, moving towards the limit
  EXPECT_FALSE(Apply(Command::Velocity(2, w, 1.0), s, o).status.ok()) << "a long watchdog at -4 deg/s would leave travel";
  const Transition stop = Apply(Command::Velocity(3, Twist6::Zero(), 1.0), s, o);
  EXPECT_TRUE(stop.status.ok()) << stop.status.ToString();
  s = stop.state;
  for (int k = 0; k < 100; ++k) {
    s = Advance(s, 0.01, o).state;
    ASSERT_TRUE(o.limits.travel[3].Contains(s.q[3]));
  }
}

TEST(StageMotion, ModelThatLeavesTravelFaults) {
  // Unreachable through Validate: a crafted cruise across the limit.
  const StageOptions o = Exact();
  MotionState s = InitialState(o);
  s.q = C(5999, 0, 0, 0, 0, 0);
  s.qdot = C(1000, 0, 0, 0, 0, 0);
  s.segment = Segment::kCruise;
  s.segment_q0 = s.q;
  s.segment_v0 = s.qdot;
  s.active = {4, "", CommandKind::kVelocity};
  const Advanced a = Advance(s, 0.01, o);
  EXPECT_EQ(a.state.Phase(), MotionPhase::kFault);
  EXPECT_NE(a.state.fault.find("travel exceeded: x_um"), std::string::npos) << a.state.fault;
  ASSERT_EQ(a.events.size(), 1u);
  EXPECT_EQ(a.events[0].kind, EventKind::kAborted);
  EXPECT_TRUE(a.state.qdot.isZero(0.0));
}

TEST(StageKinematics, AngleRatesMatchTheAngularVelocityByFiniteDifferences) {
  const Coords q = C(0, 0, 0, 0.05, -0.1, 0.2);
  const Coords qdot = C(0, 0, 0, 0.3, -0.2, 0.5);
  const double h = 1e-7;
  const Eigen::Matrix3d R0 = ToPose(q).ToIsometry().linear();
  const Eigen::Matrix3d R1 = ToPose(q + h * qdot).ToIsometry().linear();
  const Eigen::AngleAxisd dR(R1 * R0.transpose());  // spatial increment exp([w] h)
  const Eigen::Vector3d w_fd = dR.axis() * dR.angle() / h;
  const Twist6 twist = TwistFromCoordRates(qdot, q);
  EXPECT_NEAR((twist.tail<3>() - w_fd).norm(), 0, 1e-6);
  EXPECT_NEAR((CoordRatesFromTwist(twist, q) - qdot).norm(), 0, 1e-12);
}

TEST(StageKinematics, PivotPointStaysPutUnderRotation) {
  const Eigen::Vector3d pivot(100, -50, 500);
  const Pose6 pose{10, 20, 30, 0.05, -0.03, 0.2};
  const Eigen::Vector3d moved = PlateTransform(pose, pivot) * pivot;
  EXPECT_NEAR((moved - (pivot + Eigen::Vector3d(10, 20, 30))).norm(), 0, 1e-9);
  // With the pivot at the origin it is the plain pose.
  EXPECT_TRUE(PlateTransform(pose, Eigen::Vector3d::Zero()).isApprox(pose.ToIsometry(), 1e-12));
}

}  // namespace
}  // namespace semvs::stage
