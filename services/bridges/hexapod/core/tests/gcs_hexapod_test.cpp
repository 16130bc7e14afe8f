// GcsHexapod against the GCS controller emulator (tests/bridges/gcs_emulator.py,
// a separate process on 127.0.0.1 written from PI's command reference). No DDS:
// the test drives the backend as the stage service does, calling Poll() in a
// loop until a condition holds or a timeout passes.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <thread>

#include "gcs_emulator_process.h"
#include "semvs/bridges/gcs_hexapod.h"
#include "semvs/bridges/gcs_protocol.h"
#include "semvs/common/pose.h"

namespace semvs::bridges {
namespace {

using stage::Command;
using stage::CommandEvent;
using stage::EventKind;
using stage::MotionPhase;
using testing::GcsEmulator;

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

GcsHexapodOptions OptionsFor(const GcsEmulator& emu) {
  GcsHexapodOptions o;
  o.port = emu.port();
  o.connect_timeout_s = 2;
  o.reply_timeout_s = 0.3;
  o.poll_hz = 100;
  o.reconnect_interval_s = 0.1;
  o.move_velocity = 2.0;
  o.stage.repeatability_um = 0;
  o.stage.repeatability_rad = 0;
  return o;
}

// Drives Poll() every 2 ms (the service's tick) until `done(report)` or timeout.
struct Driver {
  explicit Driver(stage::StageBackend& b) : backend(b) {}
  stage::StageBackend& backend;
  std::vector<CommandEvent> events;
  stage::StageStatus last;

  bool Until(const std::function<bool(const stage::StageStatus&)>& done, double timeout_s = 10) {
    const double end = NowS() + timeout_s;
    while (NowS() < end) {
      stage::StageReport r = backend.Poll(NowS());
      last = r.status;
      events.insert(events.end(), r.events.begin(), r.events.end());
      if (done(last)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // the poll period, not a synchronisation
    }
    return false;
  }
  const CommandEvent* EventOf(uint64_t id) const {
    for (const CommandEvent& e : events)
      if (e.command_id == id) return &e;
    return nullptr;
  }
  bool UntilEvent(uint64_t id, double timeout_s = 10) {
    return Until([&](const stage::StageStatus&) { return EventOf(id) != nullptr; }, timeout_s);
  }
};

size_t Count(const std::vector<std::string>& v, const std::string& prefix) {
  size_t n = 0;
  for (const auto& s : v) n += s.rfind(prefix, 0) == 0;
  return n;
}

Pose6 PoseUm(double x, double y, double z, double rx_deg = 0, double ry_deg = 0, double rz_deg = 0) {
  return {x, y, z, rx_deg * kDegToRad, ry_deg * kDegToRad, rz_deg * kDegToRad};
}

TEST(GcsHexapod, SetUpSendsHaltReadyServoReferencePivotVelocity) {
  GcsEmulator emu({"--servo-off"});
  GcsHexapodOptions o = OptionsFor(emu);
  o.stage.pivot_um = Eigen::Vector3d(0, 0, 12500);
  GcsHexapod hexapod(o, NowS());
  const auto h = emu.History();
  ASSERT_FALSE(h.empty());
  EXPECT_EQ(h.front(), "HLT");
  EXPECT_EQ(Count(h, "#7"), 1u);
  EXPECT_EQ(Count(h, "SVO? X Y Z U V W"), 1u);
  EXPECT_EQ(Count(h, "SVO X 1 Y 1 Z 1 U 1 V 1 W 1"), 1u);
  EXPECT_EQ(Count(h, "FRF? X Y Z U V W"), 1u);
  EXPECT_EQ(Count(h, "SPI R 0.0000000 S 0.0000000 T 12.5000000"), 1u);
  EXPECT_EQ(Count(h, "VLS 2.0000000"), 1u);
  EXPECT_EQ(Count(h, "POS? X Y Z U V W"), 1u);
  EXPECT_EQ(Count(h, "MOV? X Y Z U V W"), 1u);  // the setpoint of relative moves
  EXPECT_GE(Count(h, "ERR?"), 5u);  // after every set command
  EXPECT_EQ(emu.Control("state").substr(0, 9), "0.0000000");
}

TEST(GcsHexapod, UnreferencedHexapodIsRefusedUnlessReferencingIsAllowed) {
  GcsEmulator emu({"--unreferenced"});
  GcsHexapodOptions o = OptionsFor(emu);
  try {
    GcsHexapod h(o, NowS());
    FAIL() << "an unreferenced hexapod was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not referenced"), std::string::npos) << e.what();
  }
  EXPECT_EQ(Count(emu.History(), "FRF") - Count(emu.History(), "FRF?"), 0u);  // nothing moved
  o.reference_on_start = true;
  GcsHexapod h(o, NowS());
  const auto hist = emu.History();
  EXPECT_EQ(Count(hist, "FRF") - Count(hist, "FRF?"), 1u);
  EXPECT_GE(Count(hist, "#7"), 2u);  // polled until ready after FRF
}

TEST(GcsHexapod, ControllerRefusingTheSetUpIsAClearError) {
  GcsEmulator emu({"--max-velocity", "0.5"});
  GcsHexapodOptions o = OptionsFor(emu);  // move_velocity 2 > 0.5: VLS -> error 17
  try {
    GcsHexapod h(o, NowS());
    FAIL() << "VLS beyond the controller's range was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("controller error 17"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("VLS"), std::string::npos) << e.what();
  }
}

TEST(GcsHexapod, NoControllerIsAClearError) {
  GcsHexapodOptions o;
  o.port = 9;  // discard port: nothing listens on loopback
  o.connect_timeout_s = 0.5;
  try {
    GcsHexapod h(o, NowS());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot connect"), std::string::npos) << e.what();
  }
}

TEST(GcsHexapod, MoveChecksReachabilityThenIsDoneOnlyOnTarget) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  emu.Clear();
  ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(1, PoseUm(1000, -500, 250, 0.5, 0, -1)), NowS()).ok());
  const auto sent = emu.History();
  ASSERT_GE(sent.size(), 2u);
  // Targets on the stage's 1 urad grid: 0.5 deg reads 0.5000203 deg (docs/stage.md, quantisation).
  EXPECT_EQ(sent[0], "VMO? X 1.0000000 Y -0.5000000 Z 0.2500000 U 0.5000203 V 0.0000000 W -0.9999832");
  EXPECT_EQ(sent[1], "MOV X 1.0000000 Y -0.5000000 Z 0.2500000 U 0.5000203 V 0.0000000 W -0.9999832");
  EXPECT_EQ(sent[2], "ERR?");
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kMoving; }));
  ASSERT_TRUE(d.UntilEvent(1));
  bool moving = true;
  const auto p = emu.Positions(&moving);
  EXPECT_FALSE(moving);  // DONE only once the controller stopped
  const CommandEvent* e = d.EventOf(1);
  EXPECT_EQ(e->kind, EventKind::kDone) << e->reason;
  EXPECT_NEAR(e->pose.x_um, 1000, 1e-3);
  EXPECT_NEAR(e->pose.rz_rad, -1 * kDegToRad, 1e-6);
  EXPECT_NEAR(p[0], 1.0, 1e-9);
  const auto all = emu.History();
  EXPECT_GE(Count(all, "ONT? X Y Z U V W"), 1u);
  EXPECT_GE(Count(all, "#5"), 2u);
  EXPECT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kSettled; }, 1));
  // A relative move adds to the setpoint.
  ASSERT_TRUE(hexapod.Execute(Command::MoveRelative(2, PoseUm(500, 0, 0)), NowS()).ok());
  ASSERT_TRUE(d.UntilEvent(2));
  EXPECT_NEAR(d.EventOf(2)->pose.x_um, 1500, 1e-3);
}

TEST(GcsHexapod, MoveUnreachableForTheControllerIsRefusedAndNothingMoves) {
  GcsEmulator emu;  // workspace radius 5.5 mm: (5, 5) mm is inside the box, outside the workspace
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  emu.Clear();
  const Status s = hexapod.Execute(Command::MoveAbsolute(1, PoseUm(5000, 5000, 0)), NowS());
  EXPECT_EQ(s.code(), StatusCode::kRefused);
  EXPECT_NE(s.message().find("VMO?"), std::string::npos) << s.message();
  EXPECT_EQ(emu.Sent("VMO?").size(), 1u);
  EXPECT_TRUE(emu.Sent("MOV").empty());
}

TEST(GcsHexapod, RefusesWhatValidateRefusesWithoutTalkingToTheController) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  emu.Clear();
  const Status out = hexapod.Execute(Command::MoveAbsolute(1, PoseUm(7000, 0, 0)), NowS());
  EXPECT_EQ(out.code(), StatusCode::kRefused);
  EXPECT_NE(out.message().find("outside travel"), std::string::npos) << out.message();
  EXPECT_EQ(hexapod.Execute(Command::MoveAbsolute(2, PoseUm(NAN, 0, 0)), NowS()).code(), StatusCode::kInvalidInput);
  EXPECT_EQ(hexapod.Execute(Command::Velocity(3, Twist6::Zero(), 0), NowS()).code(),
            StatusCode::kInvalidInput);
  Twist6 fast = Twist6::Zero();
  fast[0] = 3000;  // above the 2 mm/s max speed
  EXPECT_EQ(hexapod.Execute(Command::Velocity(4, fast, 0.1), NowS()).code(), StatusCode::kRefused);
  EXPECT_TRUE(emu.History().empty());  // nothing sent: no VMO?, no MOV
}

TEST(GcsHexapod, StopDuringMotionHaltsAtOnceAndEndsAtRest) {
  GcsEmulator emu;
  GcsHexapodOptions o = OptionsFor(emu);
  o.move_velocity = 1.0;
  GcsHexapod hexapod(o, NowS());
  Driver d{hexapod};
  ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(1, PoseUm(4000, 0, 0)), NowS()).ok());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.pose.x_um > 100; }));
  emu.Clear();
  hexapod.Stop("test stop", NowS());
  EXPECT_EQ(emu.History().front(), "HLT");
  ASSERT_TRUE(d.UntilEvent(1));
  EXPECT_EQ(d.EventOf(1)->kind, EventKind::kAborted);
  EXPECT_NE(d.EventOf(1)->reason.find("test stop"), std::string::npos);
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kSettled; }, 2));
  bool moving = true;
  const double x_mm = emu.Positions(&moving)[0];
  EXPECT_FALSE(moving);
  EXPECT_LT(x_mm, 1.0);  // stopped well short of the 4 mm target
  EXPECT_NEAR(d.last.pose.x_um, x_mm * 1000, 1e-3);
}

TEST(GcsHexapod, HaltThatDoesNotStopInTimeEscalatesToStp) {
  GcsEmulator emu({"--halt-s", "3"});  // a controller that brakes for 3 s
  GcsHexapodOptions o = OptionsFor(emu);
  o.halt_timeout_s = 0.1;
  GcsHexapod hexapod(o, NowS());
  Driver d{hexapod};
  ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(1, PoseUm(4000, 0, 0)), NowS()).ok());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.pose.x_um > 100; }));
  emu.Clear();
  hexapod.Stop("test", NowS());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kSettled; }, 2));
  const auto h = emu.History();
  EXPECT_EQ(h.front(), "HLT");
  EXPECT_EQ(Count(h, "STP"), 1u);
  bool moving = true;
  emu.Positions(&moving);
  EXPECT_FALSE(moving);
}

TEST(GcsHexapod, StopCommandIsDoneAtRestAndAbortsTheMove) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(1, PoseUm(3000, 0, 0)), NowS()).ok());
  ASSERT_TRUE(hexapod.Execute(Command::Stop(2), NowS()).ok());
  ASSERT_TRUE(d.UntilEvent(2));
  EXPECT_EQ(d.EventOf(1)->kind, EventKind::kAborted);
  EXPECT_EQ(d.EventOf(2)->kind, EventKind::kDone);
}

TEST(GcsHexapod, VelocityIsShortMovesAndTheWatchdogHalts) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  emu.Clear();
  Twist6 v = Twist6::Zero();
  v[0] = 200;  // um/s
  const double t0 = NowS();
  ASSERT_TRUE(hexapod.Execute(Command::Velocity(1, v, 0.3), t0).ok());
  ASSERT_TRUE(d.UntilEvent(1, 3));
  const double t_end = NowS() - t0;
  const CommandEvent* e = d.EventOf(1);
  EXPECT_EQ(e->kind, EventKind::kAborted);
  EXPECT_NE(e->reason.find("watchdog"), std::string::npos) << e->reason;
  EXPECT_LT(t_end, 0.3 + 0.05) << "watchdog late";
  EXPECT_GE(t_end, 0.3);
  const auto h = emu.History();
  EXPECT_EQ(h.front().rfind("VMO? X 0.0600000", 0), 0u) << h.front();  // the end of the envelope
  const auto moves = emu.Sent("MOV ");
  EXPECT_GE(moves.size(), 10u);
  EXPECT_GE(Count(h, "VLS 0.2000000"), 1u);
  EXPECT_EQ(Count(h, "HLT"), 1u);
  double max_x = 0;
  for (const std::string& m : moves) max_x = std::max(max_x, std::stod(m.substr(6)));
  EXPECT_LE(max_x, 0.060 + 1e-9);  // never a target past the watchdog deadline
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kSettled; }, 2));
  bool moving = true;
  const double x_mm = emu.Positions(&moving)[0];
  EXPECT_FALSE(moving);
  EXPECT_GT(x_mm, 0.030);
  EXPECT_LE(x_mm, 0.060 + 1e-9);
}

TEST(GcsHexapod, RenewedVelocityKeepsMovingWithoutTerminalEvents) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  Twist6 v = Twist6::Zero();
  v[1] = -300;
  const double t0 = NowS();
  uint64_t id = 0;
  while (NowS() - t0 < 0.6) {
    ASSERT_TRUE(hexapod.Execute(Command::Velocity(++id, v, 0.2), NowS()).ok());
    const double renew = NowS() + 0.05;
    d.Until([&](const stage::StageStatus&) { return NowS() >= renew; }, 1);
  }
  EXPECT_TRUE(d.events.empty()) << d.events.front().reason;
  ASSERT_TRUE(d.UntilEvent(id, 1));
  EXPECT_NE(d.EventOf(id)->reason.find("watchdog"), std::string::npos);
  EXPECT_LT(d.last.pose.y_um, -150);
}

TEST(GcsHexapod, VelocityTowardsTheWorkspaceEdgeIsRefusedByVmo) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(1, PoseUm(5400, 0, 0)), NowS()).ok());
  ASSERT_TRUE(d.UntilEvent(1));
  emu.Clear();
  Twist6 v = Twist6::Zero();
  v[0] = 100;  // reaches 5.55 mm (> 5.5 mm radius) before the 1.5 s watchdog; inside the 6 mm box
  const Status s = hexapod.Execute(Command::Velocity(2, v, 1.5), NowS());
  EXPECT_EQ(s.code(), StatusCode::kRefused);
  EXPECT_NE(s.message().find("VMO?"), std::string::npos) << s.message();
  EXPECT_TRUE(emu.Sent("MOV").empty());
  v[0] = -100;  // away from the edge: accepted
  EXPECT_TRUE(hexapod.Execute(Command::Velocity(3, v, 0.2), NowS()).ok());
}

TEST(GcsHexapod, VelocityStepRefusedByTheControllerAbortsWithItsCode) {
  GcsEmulator emu({"--max-velocity", "2.5"});  // VLS above 2.5 -> error 17
  GcsHexapodOptions o = OptionsFor(emu);
  o.stage.limits.max_angular_speed_rad_s = 5 * kDegToRad;
  GcsHexapod hexapod(o, NowS());
  Driver d{hexapod};
  Twist6 v = Twist6::Zero();
  v[5] = 3 * kDegToRad;  // 3 deg/s: VLS 3 > 2.5
  const Status s = hexapod.Execute(Command::Velocity(1, v, 0.2), NowS());
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_TRUE(d.UntilEvent(1, 1));
  EXPECT_EQ(d.EventOf(1)->kind, EventKind::kAborted);
  EXPECT_NE(d.EventOf(1)->reason.find("controller error 17"), std::string::npos) << d.EventOf(1)->reason;
}

TEST(GcsHexapod, ZeroTwistComesToRestAndIsDone) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  Twist6 v = Twist6::Zero();
  v[2] = 100;
  ASSERT_TRUE(hexapod.Execute(Command::Velocity(1, v, 1.0), NowS()).ok());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.pose.z_um > 5; }, 2));
  ASSERT_TRUE(hexapod.Execute(Command::Velocity(2, Twist6::Zero(), 0.1), NowS()).ok());
  ASSERT_TRUE(d.UntilEvent(2, 2));
  EXPECT_EQ(d.EventOf(2)->kind, EventKind::kDone);
  EXPECT_EQ(d.EventOf(1)->kind, EventKind::kAborted);  // superseded
}

TEST(GcsHexapod, ControllerErrorFaultsWithCodeAndTextUntilAStop) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(1, PoseUm(3000, 0, 0)), NowS()).ok());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.pose.x_um > 50; }));
  emu.Clear();
  EXPECT_EQ(emu.Control("error 504"), "ok");
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kFault; }, 1));
  EXPECT_NE(d.last.fault.find("controller error 504 (following error)"), std::string::npos) << d.last.fault;
  ASSERT_NE(d.EventOf(1), nullptr);
  EXPECT_EQ(d.EventOf(1)->kind, EventKind::kAborted);
  EXPECT_NE(d.EventOf(1)->reason.find("504"), std::string::npos);
  EXPECT_GE(emu.Sent("HLT").size(), 1u);
  const Status refused = hexapod.Execute(Command::MoveAbsolute(2, PoseUm(0, 0, 0)), NowS());
  EXPECT_EQ(refused.code(), StatusCode::kRefused);
  EXPECT_NE(refused.message().find("fault"), std::string::npos);
  hexapod.Stop("acknowledge", NowS());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kSettled; }, 1));
  ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(3, PoseUm(0, 0, 0)), NowS()).ok());
  ASSERT_TRUE(d.UntilEvent(3));
  EXPECT_EQ(d.EventOf(3)->kind, EventKind::kDone);
}

// The link: dropped by the controller, then back. Fault at once, HLT first on
// the new connection, fault kept until a stop, nothing resumes.
TEST(GcsHexapod, DroppedConnectionFaultsFastAndReconnectStaysStopped) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  Twist6 v = Twist6::Zero();
  v[0] = 100;
  ASSERT_TRUE(hexapod.Execute(Command::Velocity(1, v, 5.0), NowS()).ok());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.pose.x_um > 5; }, 2));
  ASSERT_EQ(emu.Control("drop"), "ok");
  const double t_drop = NowS();
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kFault; }, 2));
  const double fault_after_s = NowS() - t_drop;
  EXPECT_LT(fault_after_s, 1.0);
  std::printf("connection dropped -> fault: %.1f ms\n", fault_after_s * 1e3);
  EXPECT_NE(d.last.fault.find("connection"), std::string::npos) << d.last.fault;
  ASSERT_NE(d.EventOf(1), nullptr);
  EXPECT_EQ(d.EventOf(1)->kind, EventKind::kAborted);
  // Reconnected: the first command on the new connection is HLT; the fault stays.
  emu.Clear();
  ASSERT_TRUE(d.Until([&](const stage::StageStatus&) { return emu.Control("connections") == "2"; }, 3));
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.fault.find("reconnected") != std::string::npos; }, 3));
  const auto h = emu.History();
  ASSERT_FALSE(h.empty());
  EXPECT_EQ(h.front(), "HLT");
  EXPECT_TRUE(emu.Sent("MOV").empty()) << "motion resumed after the reconnect";
  bool braking = true;  // the HLT on reconnect brakes within the emulator's 20 ms
  for (const double end = NowS() + 1; braking && NowS() < end;) emu.Positions(&braking);
  ASSERT_FALSE(braking);
  const double x_before = emu.Positions()[0];
  d.Until([](const stage::StageStatus&) { return false; }, 0.3);  // time passes: nothing may move
  bool moving = true;
  EXPECT_DOUBLE_EQ(emu.Positions(&moving)[0], x_before);
  EXPECT_FALSE(moving);
  EXPECT_EQ(d.last.motion, MotionPhase::kFault);
  EXPECT_EQ(hexapod.Execute(Command::MoveRelative(2, PoseUm(10, 0, 0)), NowS()).code(), StatusCode::kRefused);
  hexapod.Stop("acknowledge", NowS());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kSettled; }, 1));
  ASSERT_TRUE(hexapod.Execute(Command::MoveRelative(3, PoseUm(10, 0, 0)), NowS()).ok());
  ASSERT_TRUE(d.UntilEvent(3));
  EXPECT_EQ(d.EventOf(3)->kind, EventKind::kDone);
}

TEST(GcsHexapod, SilentControllerIsALostLinkAndAStopWhileDisconnectedKeepsTheFault) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  ASSERT_EQ(emu.Control("freeze on"), "ok");
  const double t0 = NowS();
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kFault; }, 2));
  EXPECT_LT(NowS() - t0, 1.0);
  EXPECT_NE(d.last.fault.find("no complete reply"), std::string::npos) << d.last.fault;
  ASSERT_TRUE(hexapod.Execute(Command::Stop(1), NowS()).ok());  // never refused...
  ASSERT_TRUE(d.UntilEvent(1, 1));
  EXPECT_EQ(d.EventOf(1)->kind, EventKind::kAborted);  // ...but cannot acknowledge without a controller
  d.Until([](const stage::StageStatus&) { return false; }, 0.2);
  EXPECT_EQ(d.last.motion, MotionPhase::kFault);
  ASSERT_EQ(emu.Control("freeze off"), "ok");
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.fault.find("reconnected") != std::string::npos; }, 3));
  hexapod.Stop("acknowledge", NowS());
  ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.motion == MotionPhase::kSettled; }, 1));
}

TEST(GcsHexapod, SlowRepliesWithinTheTimeoutStillWork) {
  GcsEmulator emu;
  GcsHexapod hexapod(OptionsFor(emu), NowS());
  Driver d{hexapod};
  ASSERT_EQ(emu.Control("delay 40"), "ok");
  ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(1, PoseUm(200, 0, 0)), NowS()).ok());
  ASSERT_TRUE(d.UntilEvent(1, 10));
  EXPECT_EQ(d.EventOf(1)->kind, EventKind::kDone);
  EXPECT_NE(d.last.motion, MotionPhase::kFault) << d.last.fault;
}

TEST(GcsHexapod, DestructionHaltsTheStage) {
  GcsEmulator emu;
  {
    GcsHexapod hexapod(OptionsFor(emu), NowS());
    Driver d{hexapod};
    ASSERT_TRUE(hexapod.Execute(Command::MoveAbsolute(1, PoseUm(3000, 0, 0)), NowS()).ok());
    ASSERT_TRUE(d.Until([](const stage::StageStatus& s) { return s.pose.x_um > 50; }));
    emu.Clear();
  }
  const auto h = emu.History();
  ASSERT_FALSE(h.empty());
  EXPECT_EQ(h.front(), "HLT");
  const double end = NowS() + 1;
  bool moving = true;
  while (moving && NowS() < end) emu.Positions(&moving);
  EXPECT_FALSE(moving);
  EXPECT_LT(emu.Positions()[0], 1.0);
}

TEST(GcsHexapodOptions, BadOptionsAreRefused) {
  auto refused = [](const std::string& yaml) {
    try {
      ReadGcsHexapodOptions(YAML::Load(yaml));
      return std::string();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
  };
  EXPECT_NE(refused("{port: 0}").find("port"), std::string::npos);
  EXPECT_NE(refused("{port: 70000}").find("port"), std::string::npos);
  EXPECT_NE(refused("{poll_hz: 0}").find("poll_hz"), std::string::npos);
  EXPECT_NE(refused("{connect_timeout_s: -1}").find("connect_timeout_s"), std::string::npos);
  EXPECT_NE(refused("{axes: [X, Y, Z, U, V]}").find("axes"), std::string::npos);
  EXPECT_NE(refused("{axes: [X, X, Z, U, V, W]}").find("twice"), std::string::npos);
  EXPECT_NE(refused("{axes: [X, 'Y Z', Z, U, V, W]}").find("axis name"), std::string::npos);
  EXPECT_NE(refused("{hots: 1.2.3.4}").find("hots"), std::string::npos);
  EXPECT_NE(refused("{host: ''}").find("host"), std::string::npos);
  EXPECT_NE(refused("{limits: {time_mode: fast}}").find("simulator"), std::string::npos);
  EXPECT_NE(refused("{limits: {travel: {x_um: [1, -1]}}}").find("travel"), std::string::npos);
  // A scalar or a list as `limits` is an InputError naming it, not a YAML::BadSubscript (fuzz target option_tables).
  EXPECT_NE(refused("{limits: Table 5.1}").find("limits must be a map"), std::string::npos);
  EXPECT_NE(refused("{limits: [1, 2]}").find("limits must be a map"), std::string::npos);
  EXPECT_EQ(refused("{host: 127.0.0.1, port: 50000, poll_hz: 20, axes: [A, B, C, D, E, F]}"), "");
  const GcsHexapodOptions o = ReadGcsHexapodOptions(YAML::Load("{}"));
  EXPECT_EQ(o.port, 50000);
  EXPECT_EQ(o.axes, (std::vector<std::string>{"X", "Y", "Z", "U", "V", "W"}));
}

}  // namespace
}  // namespace semvs::bridges
