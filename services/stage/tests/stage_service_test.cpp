// Service-level tests of semvs-stage: real processes on a private domain,
// waiting on samples and replies with timeouts (never on sleeps).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using StageClient = dds::Client<msg::StageCommand, msg::StageReply>;
using Seconds = std::chrono::duration<double>;

// Default repeatability of the sim (5 nm, 1 urad, 1 sigma): 10 sigma bounds.
constexpr double kTolUm = 0.05;
constexpr double kTolRad = 1e-5;

struct StateWatch {
  explicit StateWatch(dds::Participant& p)
      : reader(p.MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState)) {}
  // Waits for a state sample satisfying `pred`; nullopt on timeout.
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

msg::StageCommand Velocity(double vx_um_s, double timeout_s) {
  msg::StageCommand c;
  c.kind(msg::STAGE_VELOCITY);
  Twist6 t = Twist6::Zero();
  t[0] = vx_um_s;
  c.twist(dds::ToMsgTwist(t));
  c.timeout_s(timeout_s);
  return c;
}

bool AtRest(const msg::StageState& s) {
  return dds::FromMsg(s.velocity()).isZero(0.0) && s.motion() != msg::MOTION_MOVING;
}

void ExpectPoseNear(const Pose6& a, const Pose6& b) {
  EXPECT_NEAR(a.x_um, b.x_um, kTolUm);
  EXPECT_NEAR(a.y_um, b.y_um, kTolUm);
  EXPECT_NEAR(a.z_um, b.z_um, kTolUm);
  EXPECT_NEAR(a.rx_rad, b.rx_rad, kTolRad);
  EXPECT_NEAR(a.ry_rad, b.ry_rad, kTolRad);
  EXPECT_NEAR(a.rz_rad, b.rz_rad, kTolRad);
}

TEST(StageService, RelativeMoveArrivesAndIsReportedSettledAtTheRightPose) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  StageClient client(t.participant(), dds::topics::kStageCommand);
  StateWatch watch(t.participant());

  const Pose6 delta{120.5, -40.25, 15, 0.01 * kDegToRad, -0.02 * kDegToRad, 0.5 * kDegToRad};
  uint64_t id = 0;
  auto accepted = client.Call(Move(msg::STAGE_MOVE_RELATIVE, delta), 20s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString() << stage.Log();
  EXPECT_EQ(accepted->phase(), msg::STAGE_REPLY_ACCEPTED);
  EXPECT_EQ(accepted->status().code(), msg::REPLY_ACCEPTED);

  auto done = client.WaitReply(id, 20s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << stage.Log();
  EXPECT_EQ(done->phase(), msg::STAGE_REPLY_DONE) << done->status().message();
  ExpectPoseNear(dds::FromMsg(done->pose()), delta);  // from the home pose

  auto settled = watch.WaitFor(
      [&](const msg::StageState& s) { return s.motion() == msg::MOTION_SETTLED && s.last_command_id() == id; }, 10s);
  ASSERT_TRUE(settled.has_value()) << stage.Log();
  ExpectPoseNear(dds::FromMsg(settled->pose()), delta);
  EXPECT_TRUE(dds::FromMsg(settled->velocity()).isZero(0.0));

  // A second relative move composes onto the first (setpoint, not landing).
  auto again = client.Call(Move(msg::STAGE_MOVE_RELATIVE, {-20.5, 0, 0, 0, 0, 0}), 20s, &id);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  auto done2 = client.WaitReply(id, 20s);
  ASSERT_TRUE(done2.ok());
  EXPECT_EQ(done2->phase(), msg::STAGE_REPLY_DONE);
  EXPECT_NEAR(dds::FromMsg(done2->pose()).x_um, 100.0, kTolUm);
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(StageService, RefusedMoveLeavesThePoseUnchangedAndSaysWhy) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  StageClient client(t.participant(), dds::topics::kStageCommand);
  StateWatch watch(t.participant());
  uint64_t id = 0;
  ASSERT_TRUE(client.Call(Move(msg::STAGE_MOVE_ABSOLUTE, {10, 20, 30, 0, 0, 0}), 20s, &id).ok());
  ASSERT_TRUE(client.WaitReply(id, 20s).ok());
  const auto before = watch.WaitFor(
      [&](const msg::StageState& s) { return s.motion() == msg::MOTION_SETTLED && s.last_command_id() == id; }, 10s);
  ASSERT_TRUE(before.has_value());

  auto out = client.Call(Move(msg::STAGE_MOVE_ABSOLUTE, {0, 0, 4000, 0, 0, 0}), 20s);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), StatusCode::kRefused);
  EXPECT_NE(out.status().message().find("z_um target 4000 um outside travel"), std::string::npos)
      << out.status().message();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto bad = client.Call(Move(msg::STAGE_MOVE_RELATIVE, {nan, 0, 0, 0, 0, 0}), 20s);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("not finite"), std::string::npos) << bad.status().message();
  auto slow = client.Call(Velocity(100, 0.0), 20s);  // no watchdog timeout
  ASSERT_FALSE(slow.ok());
  EXPECT_NE(slow.status().message().find("watchdog"), std::string::npos) << slow.status().message();

  // A state published after the refusals: same pose, same last command.
  const uint64_t seq0 = before->header().seq();
  auto after = watch.WaitFor([&](const msg::StageState& s) { return s.header().seq() > seq0 + 3; }, 10s);
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(dds::FromMsg(after->pose()).AsVector(), dds::FromMsg(before->pose()).AsVector());
  EXPECT_EQ(after->last_command_id(), id);
  EXPECT_EQ(after->motion(), msg::MOTION_SETTLED);
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(StageService, StateIsPublishedAtTheConfiguredRate) {
  ServiceTest t;
  Process& stage = t.Start("stage", {"--set", "rate_hz=50"});
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  StateWatch watch(t.participant());
  auto first = watch.WaitFor([](const msg::StageState&) { return true; }, 10s);
  ASSERT_TRUE(first.has_value());
  const auto t0 = dds::Clock::now();
  const uint64_t seq0 = first->header().seq();
  auto later = watch.WaitFor([&](const msg::StageState& s) { return s.header().seq() >= seq0 + 50; }, 10s);
  ASSERT_TRUE(later.has_value());
  const double rate = 50.0 / Seconds(dds::Clock::now() - t0).count();
  std::printf("[stage] state rate measured %.1f Hz (configured 50 Hz)\n", rate);
  EXPECT_GT(rate, 25);  // loose: a loaded CI box may lag, never run double
  EXPECT_LT(rate, 75);
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(StageService, WatchdogStopsAVelocityThatIsNotRenewedAndRepliesAborted) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  StageClient client(t.participant(), dds::topics::kStageCommand);
  StateWatch watch(t.participant());
  uint64_t id = 0;
  ASSERT_TRUE(client.Call(Velocity(200, 0.2), 20s, &id).ok());
  auto moving = watch.WaitFor([](const msg::StageState& s) { return s.motion() == msg::MOTION_MOVING; }, 10s);
  ASSERT_TRUE(moving.has_value());
  auto aborted = client.WaitReply(id, 10s);
  ASSERT_TRUE(aborted.ok()) << aborted.status().ToString();
  EXPECT_EQ(aborted->phase(), msg::STAGE_REPLY_ABORTED);
  EXPECT_NE(aborted->status().message().find("watchdog"), std::string::npos) << aborted->status().message();
  auto rest = watch.WaitFor(AtRest, 10s);
  ASSERT_TRUE(rest.has_value());
  // 200 um/s for 0.2 s (minus half the 10 ms ramp) plus a 0.1 um brake.
  EXPECT_NEAR(dds::FromMsg(rest->pose()).x_um, 200 * (0.2 - 0.005) + 0.1, 0.5);
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(StageService, StopTopicHaltsAtOnce) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  StageClient client(t.participant(), dds::topics::kStageCommand);
  StateWatch watch(t.participant());
  auto stop_writer = t.participant().MakeWriter<msg::StageStop>(dds::topics::kStageStop, dds::qos::kCommand);
  ASSERT_TRUE(stop_writer->WaitForMatch(1, 10s));
  uint64_t id = 0;
  ASSERT_TRUE(client.Call(Velocity(300, 5.0), 20s, &id).ok());
  ASSERT_TRUE(watch.WaitFor([](const msg::StageState& s) { return s.motion() == msg::MOTION_MOVING; }, 10s));
  msg::StageStop stop;
  stop.reason("test");
  const auto t0 = dds::Clock::now();
  ASSERT_TRUE(stop_writer->Write(stop));
  auto rest = watch.WaitFor(AtRest, 10s);
  ASSERT_TRUE(rest.has_value());
  const double latency_ms = 1e3 * Seconds(dds::Clock::now() - t0).count();
  std::printf("[stage] stop topic -> state at rest: %.1f ms (velocity timeout 5 s)\n", latency_ms);
  EXPECT_LT(latency_ms, 2000);  // far below the 5 s watchdog: the stop did it
  auto aborted = client.WaitReply(id, 10s);
  ASSERT_TRUE(aborted.ok());
  EXPECT_EQ(aborted->phase(), msg::STAGE_REPLY_ABORTED);
  EXPECT_NE(aborted->status().message().find("stop topic: test"), std::string::npos);
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(StageService, StopCommandIsAcceptedThenDoneAndAbortsTheMotion) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  StageClient client(t.participant(), dds::topics::kStageCommand);
  uint64_t vel_id = 0, stop_id = 0;
  ASSERT_TRUE(client.Call(Velocity(-250, 5.0), 20s, &vel_id).ok());
  msg::StageCommand stop;
  stop.kind(msg::STAGE_STOP);
  auto accepted = client.Call(stop, 20s, &stop_id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  EXPECT_EQ(accepted->phase(), msg::STAGE_REPLY_ACCEPTED);
  auto done = client.WaitReply(stop_id, 10s);
  ASSERT_TRUE(done.ok()) << done.status().ToString();
  EXPECT_EQ(done->phase(), msg::STAGE_REPLY_DONE);
  auto aborted = client.WaitReply(vel_id, 10s);
  ASSERT_TRUE(aborted.ok());
  EXPECT_EQ(aborted->phase(), msg::STAGE_REPLY_ABORTED);
  EXPECT_NE(aborted->status().message().find("stop command"), std::string::npos) << aborted->status().message();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

// Starts a commander process renewing a velocity command, kills it (SIGKILL),
// and returns the time from the kill to a state at rest (seconds).
// With `claimed_requester`, the commander lies about its identity in the
// request's requester field.
double KillCommanderAndMeasureStop(ServiceTest& t, Process& stage, double timeout_s,
                                   const std::string& claimed_requester = "") {
  StateWatch watch(t.participant());
  char timeout_arg[32];
  std::snprintf(timeout_arg, sizeof timeout_arg, "%g", timeout_s);
  std::vector<std::string> args{"bench", "stage-peer", "--vx", "150", "--timeout-s", timeout_arg, "--period-ms", "50"};
  if (!claimed_requester.empty()) args.insert(args.end(), {"--spoof-requester", claimed_requester});
  Process& commander = t.StartExecutable("commander", BinDir() + "/semvs", args);
  auto moving = watch.WaitFor(
      [](const msg::StageState& s) { return std::abs(dds::FromMsg(s.velocity())[0] - 150) < 1e-6; }, 20s);
  if (!moving) {
    ADD_FAILURE() << "the commander never got the stage moving\n" << commander.Log() << stage.Log();
    return -1;
  }
  const auto t0 = dds::Clock::now();
  commander.Kill();
  auto rest = watch.WaitFor(AtRest, 20s);
  if (!rest) {
    ADD_FAILURE() << "the stage did not stop after its commander died\n" << stage.Log();
    return -1;
  }
  return Seconds(dds::Clock::now() - t0).count();
}

TEST(StageService, KilledVelocityCommanderStopsTheStageWithinItsTimeout) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  const double timeout_s = 0.3;
  const double latency_s = KillCommanderAndMeasureStop(t, stage, timeout_s);
  std::printf("[stage] commander killed -> stage at rest: %.1f ms (velocity timeout %.0f ms, renewals every 50 ms)\n",
              latency_s * 1e3, timeout_s * 1e3);
  ASSERT_GE(latency_s, 0);
  EXPECT_LT(latency_s, timeout_s + 1.0);  // loose on purpose: the figure is printed
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(StageService, LostCommanderStopsAVelocityBeforeALongTimeoutExpires) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  const double timeout_s = 5.0;  // the longest accepted: only liveliness can stop it sooner
  const double latency_s = KillCommanderAndMeasureStop(t, stage, timeout_s);
  std::printf("[stage] commander killed -> stage at rest: %.1f ms (velocity timeout %.0f ms: liveliness, 1 s lease)\n",
              latency_s * 1e3, timeout_s * 1e3);
  ASSERT_GE(latency_s, 0);
  EXPECT_LT(latency_s, timeout_s - 0.5);
  EXPECT_NE(stage.Log().find("lost during a velocity motion"), std::string::npos) << stage.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

// The stage owns a velocity by the writer's DDS identity: a commander whose
// requester field names someone else (here another, live participant: the
// test's own) is still stopped by its own loss, long before the watchdog.
TEST(StageService, LostCommanderThatLiesAboutItsIdentityIsStillStopped) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  const double timeout_s = 5.0;
  const double latency_s = KillCommanderAndMeasureStop(t, stage, timeout_s, t.participant().guid_prefix());
  std::printf("[stage] lying commander killed -> stage at rest: %.1f ms (velocity timeout %.0f ms)\n",
              latency_s * 1e3, timeout_s * 1e3);
  ASSERT_GE(latency_s, 0);
  EXPECT_LT(latency_s, timeout_s - 0.5);
  EXPECT_NE(stage.Log().find("lost during a velocity motion"), std::string::npos) << stage.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(StageService, CliMovesReadsStateAndReportsRefusals) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  const std::string semvs = BinDir() + "/semvs";
  Process& move = t.StartExecutable("cli-move", semvs, {"stage", "move", "--rel", "10,0,-5,0,0,1", "--wait"});
  EXPECT_EQ(move.Wait(30s), 0) << move.Log();
  EXPECT_NE(move.Log().find("settled at x "), std::string::npos) << move.Log();
  Process& refused = t.StartExecutable("cli-refused", semvs, {"stage", "move", "--abs", "0,0,4000,0,0,0"});
  EXPECT_EQ(refused.Wait(30s), 3) << refused.Log();
  EXPECT_NE(refused.Log().find("outside travel"), std::string::npos) << refused.Log();
  Process& state = t.StartExecutable("cli-state", semvs, {"stage", "state", "--json"});
  EXPECT_EQ(state.Wait(30s), 0) << state.Log();
  EXPECT_NE(state.Log().find("\"motion\": \"settled\""), std::string::npos) << state.Log();
  EXPECT_NE(state.Log().find("\"rz_deg\": 0.99"), std::string::npos) << state.Log();  // 1 deg on the 1 urad grid
  Process& stop = t.StartExecutable("cli-stop", semvs, {"stage", "stop"});
  EXPECT_EQ(stop.Wait(30s), 0) << stop.Log();
  Process& usage = t.StartExecutable("cli-usage", semvs, {"stage", "move", "--rel", "1,2,3"});
  EXPECT_EQ(usage.Wait(30s), 2) << usage.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

// Grabs frames until one was rendered at `pose` (the imaging service follows
// the stage state asynchronously); nullopt if none within the timeout.
std::optional<msg::Frame> GrabAt(ServiceTest& t, dds::Reader<msg::Frame>& frames, const Pose6& pose,
                                 std::chrono::milliseconds timeout) {
  dds::Client<msg::GrabRequest, msg::ColumnReply> grab(t.participant(), dds::topics::kImagingGrab);
  const auto deadline = dds::Clock::now() + timeout;
  while (dds::Clock::now() < deadline) {
    msg::GrabRequest req;
    req.count(1);
    uint64_t id = 0;
    if (!grab.Call(req, 10s, &id).ok()) continue;
    msg::Frame f;
    while (frames.WaitTake(&f, 10s))
      if (f.request_id() == id) break;
    if (f.request_id() == id && f.stage_pose_known() && dds::FromMsg(f.stage_pose()).AsVector() == pose.AsVector())
      return f;
  }
  return std::nullopt;
}

// The end-to-end check: semvs-imaging renders the sample at the pose
// semvs-stage publishes, and a stage move shifts the image by p * dx.
TEST(StageService, ImagingSimFollowsTheStagePose) {
  if (!std::filesystem::exists(BinDir() + "/semvs-imaging")) GTEST_SKIP() << "semvs-imaging is not built";
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  Process& imaging = t.Start("imaging", {"--scenario", "thesis-sem-1000x", "--set", "initial_pose=goal"});
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  StageClient client(t.participant(), dds::topics::kStageCommand);
  StateWatch watch(t.participant());

  auto home = watch.WaitFor([](const msg::StageState& s) { return s.motion() == msg::MOTION_SETTLED; }, 10s);
  ASSERT_TRUE(home.has_value());
  const auto f0 = GrabAt(t, *frames, dds::FromMsg(home->pose()), 30s);
  ASSERT_TRUE(f0.has_value()) << "no frame at the stage's home pose\n" << imaging.Log();

  const double dx_um = 5.0;
  uint64_t id = 0;
  ASSERT_TRUE(client.Call(Move(msg::STAGE_MOVE_RELATIVE, {dx_um, 0, 0, 0, 0, 0}), 20s, &id).ok());
  auto done = client.WaitReply(id, 20s);
  ASSERT_TRUE(done.ok() && done->phase() == msg::STAGE_REPLY_DONE);
  const auto f1 = GrabAt(t, *frames, dds::FromMsg(done->pose()), 30s);
  ASSERT_TRUE(f1.has_value()) << "no frame at the moved pose\n" << imaging.Log();

  const Result<Frame> a = dds::FromMsg(*f0), b = dds::FromMsg(*f1);
  ASSERT_TRUE(a.ok() && b.ok());
  cv::Mat fa, fb;
  a->image.convertTo(fa, CV_32F);
  b->image.convertTo(fb, CV_32F);
  const cv::Point2d shift = cv::phaseCorrelate(fa, fb);
  const double expected_px = dx_um / f1->pixel_size_um();
  std::printf("[stage] imaging follows stage: +%.1f um in x -> image shift (%.2f, %.2f) px, expected dx %.2f px\n",
              dx_um, shift.x, shift.y, expected_px);
  EXPECT_NEAR(shift.x, expected_px, 0.5);  // +x_F moves the image right (sim.h: X_c = x_F)
  EXPECT_LT(std::abs(shift.y), 0.5);
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(StageService, BadOptionsAreRefusedAtConfigure) {
  ServiceTest t;
  Process& a = t.Start("stage", {"--set", "rate_hz=0"});
  EXPECT_NE(a.Wait(20s), 0) << a.Log();
  Process& b = t.Start("stage", {"--set", "sim.time_mode=sometimes"});
  EXPECT_NE(b.Wait(20s), 0) << b.Log();
  Process& c = t.Start("stage", {"--set", "backend=smarpod"});
  EXPECT_NE(c.Wait(20s), 0) << c.Log();
  EXPECT_NE(c.Log().find("bridge"), std::string::npos) << c.Log();
}

}  // namespace
}  // namespace semvs::testing
