// Service-level tests of semvs-bridge-hexapod: the bridge process against the
// GCS controller emulator process (tests/bridges/gcs_emulator.py) over TCP on
// 127.0.0.1, and real DDS on a private domain between the bridge, the test and
// the project's `semvs stage` CLI. The bridge serves as service "stage".
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>

#include "gcs_emulator_process.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using bridges::testing::GcsEmulator;
using StageClient = dds::Client<msg::StageCommand, msg::StageReply>;

struct StateWatch {
  explicit StateWatch(dds::Participant& p)
      : reader(p.MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState)) {}
  std::optional<msg::StageState> WaitFor(const std::function<bool(const msg::StageState&)>& pred,
                                         std::chrono::milliseconds timeout) {
    const auto deadline = dds::Clock::now() + timeout;
    msg::StageState s;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
      if (left.count() <= 0 || !reader->WaitTake(&s, left)) return std::nullopt;
      if (pred(s)) return s;
    }
  }
  std::unique_ptr<dds::Reader<msg::StageState>> reader;
};

msg::StageCommand Move(msg::StageCommandKind kind, const Pose6& pose) {
  msg::StageCommand c;
  c.kind(kind);
  c.target(dds::ToMsg(pose));
  return c;
}

Process& StartBridge(ServiceTest& t, const GcsEmulator& emu, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"--set", "gcs.port=" + std::to_string(emu.port()), "--set", "gcs.poll_hz=100",
                                   "--set", "gcs.move_velocity=2", "--set", "gcs.reconnect_interval_s=0.1"};
  args.insert(args.end(), extra.begin(), extra.end());
  return t.StartExecutable("stage", BinDir() + "/semvs-bridge-hexapod", args);
}

TEST(BridgeHexapodService, CliMoveReachesTheControllerAndStateFollows) {
  ServiceTest t;
  GcsEmulator emu({}, t.log_dir());
  Process& bridge = StartBridge(t, emu);
  ASSERT_TRUE(t.WaitHealthy("stage")) << bridge.Log();
  const std::string semvs = BinDir() + "/semvs";
  emu.Clear();
  Process& move = t.StartExecutable("cli-move", semvs, {"stage", "move", "--rel", "150,-20,10,0,0,0.5", "--wait"});
  ASSERT_EQ(move.Wait(30s), 0) << move.Log() << bridge.Log();
  const auto moves = emu.Sent("MOV ");
  ASSERT_EQ(moves.size(), 1u);
  // On the stage's 1 urad grid, 0.5 deg is 0.5000203 deg (docs/stage.md, quantisation).
  EXPECT_EQ(moves[0], "MOV X 0.1500000 Y -0.0200000 Z 0.0100000 U 0.0000000 V 0.0000000 W 0.5000203");
  EXPECT_EQ(emu.Sent("VMO?").size(), 1u);
  EXPECT_GE(emu.Sent("ONT?").size(), 1u);
  const auto p = emu.Positions();
  EXPECT_NEAR(p[0], 0.150, 1e-9);
  EXPECT_NEAR(p[5], 0.5000203, 1e-7);

  StateWatch watch(t.participant());
  auto settled = watch.WaitFor(
      [](const msg::StageState& s) { return s.motion() == msg::MOTION_SETTLED && std::abs(s.pose().x_um() - 150) < 1e-3; },
      10s);
  ASSERT_TRUE(settled.has_value()) << bridge.Log();
  EXPECT_NEAR(settled->pose().rz_rad(), 0.5 * kDegToRad, 1e-6);

  Process& state = t.StartExecutable("cli-state", semvs, {"stage", "state", "--json"});
  ASSERT_EQ(state.Wait(30s), 0) << state.Log();
  EXPECT_NE(state.Log().find("\"x_um\": 150"), std::string::npos) << state.Log();
  // Out of the controller's workspace (VMO? = 0), inside the per-axis travel: exit 3, reason printed.
  Process& refused = t.StartExecutable("cli-refused", semvs, {"stage", "move", "--abs", "5000,5000,0,0,0,0"});
  EXPECT_EQ(refused.Wait(30s), 3) << refused.Log();
  EXPECT_NE(refused.Log().find("VMO?"), std::string::npos) << refused.Log();
  emu.Clear();
  Process& stop = t.StartExecutable("cli-stop", semvs, {"stage", "stop"});
  EXPECT_EQ(stop.Wait(30s), 0) << stop.Log();
  EXPECT_TRUE(watch.WaitFor([](const msg::StageState&) { return true; }, 5s).has_value());
  const auto end = dds::Clock::now() + 5s;  // the stop sample reaches the bridge asynchronously
  while (emu.Sent("HLT").empty() && dds::Clock::now() < end)
    watch.WaitFor([](const msg::StageState&) { return true; }, 1s);
  EXPECT_FALSE(emu.Sent("HLT").empty());
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(BridgeHexapodService, ConnectionLossFaultsOnTheStateTopicAndHealth) {
  ServiceTest t;
  GcsEmulator emu({}, t.log_dir());
  Process& bridge = StartBridge(t, emu);
  ASSERT_TRUE(t.WaitHealthy("stage")) << bridge.Log();
  StageClient client(t.participant(), dds::topics::kStageCommand);
  StateWatch watch(t.participant());
  msg::StageCommand v;
  v.kind(msg::STAGE_VELOCITY);
  Twist6 tw = Twist6::Zero();
  tw[0] = 100;
  v.twist(dds::ToMsgTwist(tw));
  v.timeout_s(5.0);
  uint64_t id = 0;
  auto accepted = client.Call(v, 20s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString() << bridge.Log();
  ASSERT_EQ(accepted->phase(), msg::STAGE_REPLY_ACCEPTED);
  ASSERT_TRUE(watch.WaitFor([](const msg::StageState& s) { return s.pose().x_um() > 5; }, 5s).has_value());
  const auto t_drop = dds::Clock::now();
  ASSERT_EQ(emu.Control("drop"), "ok");
  auto fault = watch.WaitFor([](const msg::StageState& s) { return s.motion() == msg::MOTION_FAULT; }, 3s);
  ASSERT_TRUE(fault.has_value()) << bridge.Log();
  const double ms = std::chrono::duration<double, std::milli>(dds::Clock::now() - t_drop).count();
  std::printf("connection dropped -> MOTION_FAULT on the state topic: %.1f ms\n", ms);
  EXPECT_LT(ms, 1000);
  EXPECT_NE(fault->fault().find("connection"), std::string::npos) << fault->fault();
  auto aborted = client.WaitReply(id, 5s);
  ASSERT_TRUE(aborted.ok());
  EXPECT_EQ(aborted->phase(), msg::STAGE_REPLY_ABORTED);
  // Health says so too.
  bool error_seen = false;
  const auto end = dds::Clock::now() + 5s;
  while (!error_seen && dds::Clock::now() < end) {
    auto snap = t.health().Snapshot();
    error_seen = snap.count("stage") && snap["stage"].last.level() == msg::HEALTH_ERROR;
    if (!error_seen) t.health().WaitForChange(500ms);
  }
  EXPECT_TRUE(error_seen);
  // Reconnected: still faulted, moves refused, nothing resumed; a stop acknowledges.
  ASSERT_TRUE(watch.WaitFor([](const msg::StageState& s) { return s.fault().find("reconnected") != std::string::npos; },
                            5s)
                  .has_value());
  auto refused = client.Call(Move(msg::STAGE_MOVE_RELATIVE, {10, 0, 0, 0, 0, 0}), 20s);
  EXPECT_EQ(refused.status().code(), StatusCode::kRefused);
  EXPECT_TRUE(emu.Sent("MOV").size() > 0);  // the velocity steps before the drop
  emu.Clear();
  msg::StageCommand stop;
  stop.kind(msg::STAGE_STOP);
  ASSERT_TRUE(client.Call(stop, 20s).ok());
  ASSERT_TRUE(watch.WaitFor([](const msg::StageState& s) { return s.motion() == msg::MOTION_SETTLED; }, 5s).has_value());
  EXPECT_TRUE(emu.Sent("MOV").empty()) << "motion resumed";
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(BridgeHexapodService, SigtermDuringAMoveHaltsTheController) {
  ServiceTest t;
  GcsEmulator emu({}, t.log_dir());
  Process& bridge = StartBridge(t, emu, {"--set", "gcs.move_velocity=0.5"});
  ASSERT_TRUE(t.WaitHealthy("stage")) << bridge.Log();
  StageClient client(t.participant(), dds::topics::kStageCommand);
  StateWatch watch(t.participant());
  ASSERT_TRUE(client.Call(Move(msg::STAGE_MOVE_ABSOLUTE, {3000, 0, 0, 0, 0, 0}), 20s).ok());
  ASSERT_TRUE(watch.WaitFor([](const msg::StageState& s) { return s.pose().x_um() > 20; }, 5s).has_value());
  emu.Clear();
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
  EXPECT_FALSE(emu.Sent("HLT").empty());
  bool moving = true;
  const auto end = dds::Clock::now() + 2s;
  while (moving && dds::Clock::now() < end) emu.Positions(&moving);
  EXPECT_FALSE(moving);
  EXPECT_LT(emu.Positions()[0], 2.0);
}

TEST(BridgeHexapodService, BadOptionsAndAMissingControllerAreRefusedAtConfigure) {
  ServiceTest t;
  GcsEmulator emu({}, t.log_dir());
  Process& a = StartBridge(t, emu, {"--set", "gcs.port=0"});
  EXPECT_EQ(a.Wait(20s), 2) << a.Log();
  EXPECT_NE(a.Log().find("port"), std::string::npos) << a.Log();
  Process& b = StartBridge(t, emu, {"--set", "gcs.poll_hz=-1"});
  EXPECT_EQ(b.Wait(20s), 2) << b.Log();
  Process& c = StartBridge(t, emu, {"--set", "gcs.pol_hz=10"});
  EXPECT_EQ(c.Wait(20s), 2) << c.Log();
  Process& d = StartBridge(t, emu, {"--set", "backend=sim"});
  EXPECT_EQ(d.Wait(20s), 2) << d.Log();
  Process& e = t.StartExecutable("stage", BinDir() + "/semvs-bridge-hexapod",
                                 {"--set", "gcs.port=9", "--set", "gcs.connect_timeout_s=0.3"});
  EXPECT_EQ(e.Wait(20s), 3) << e.Log();
  EXPECT_NE(e.Log().find("cannot connect"), std::string::npos) << e.Log();
}

}  // namespace
}  // namespace semvs::testing
