// Service-level tests of semvs-imaging: a real process on a private domain;
// every wait is on a sample or a reply with a timeout, never a sleep.
#include <gtest/gtest.h>

#include <chrono>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using namespace std::chrono_literals;
using GrabClient = dds::Client<msg::GrabRequest, msg::ColumnReply>;
using CommandClient = dds::Client<msg::ColumnCommand, msg::ColumnReply>;

// Small frames keep the test fast; the scenario's physics is unchanged.
const std::vector<std::string> kArgs = {"--scenario", "thesis-sem-1000x"};

std::optional<msg::Frame> WaitFrame(dds::Reader<msg::Frame>& r, uint64_t request_id, std::chrono::milliseconds timeout) {
  const auto deadline = dds::Clock::now() + timeout;
  msg::Frame f;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
    if (left.count() <= 0 || !r.WaitTake(&f, left)) return std::nullopt;
    if (f.request_id() == request_id) return f;
  }
}

TEST(ImagingService, GrabReturnsAFrameWithTheColumnInItsHeader) {
  ServiceTest t;
  auto& imaging = t.Start("imaging", kArgs);
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s)) << imaging.Log();
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  msg::GrabRequest req;
  req.count(1);
  uint64_t id = 0;
  const Result<msg::ColumnReply> accepted = grab.Call(req, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString() << imaging.Log();
  EXPECT_EQ(accepted->status().code(), msg::REPLY_ACCEPTED);
  const Result<msg::ColumnReply> done = grab.WaitReply(id, 10s);
  ASSERT_TRUE(done.ok()) << done.status().ToString();
  EXPECT_EQ(done->status().code(), msg::REPLY_OK);

  const std::optional<msg::Frame> f = WaitFrame(*frames, id, 10s);
  ASSERT_TRUE(f.has_value()) << imaging.Log();
  EXPECT_EQ(f->width(), 512u);
  EXPECT_EQ(f->height(), 512u);
  EXPECT_EQ(f->encoding(), "mono8");
  EXPECT_EQ(f->pixels().size(), 512u * 512u);
  EXPECT_DOUBLE_EQ(f->magnification(), 1000);
  EXPECT_DOUBLE_EQ(f->working_distance_mm(), 10.0);
  EXPECT_DOUBLE_EQ(f->dwell_time_us(), 3.3);
  EXPECT_NEAR(f->pixel_size_um(), 1.0 / (0.00897 * 1000 * 0.5), 1e-9);
  EXPECT_TRUE(f->stage_pose_known());
  const Result<Frame> decoded = dds::FromMsg(*f);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  cv::Scalar mean, sd;
  cv::meanStdDev(decoded->image, mean, sd);
  EXPECT_GT(sd[0], 10.0) << "a textured frame, not a blank one";
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
}

TEST(ImagingService, OutOfRangeColumnCommandIsRefusedAndChangesNothing) {
  ServiceTest t;
  auto& imaging = t.Start("imaging", kArgs);
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  auto states = t.participant().MakeReader<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
  msg::ColumnState initial;
  ASSERT_TRUE(states->WaitTake(&initial, 10s)) << "transient-local state for a late joiner";
  CommandClient column(t.participant(), dds::topics::kImagingCommand);

  for (auto [kind, value] : std::vector<std::pair<msg::ColumnCommandKind, double>>{
           {msg::COLUMN_SET_WORKING_DISTANCE, 500.0}, {msg::COLUMN_SET_MAGNIFICATION, -1.0},
           {msg::COLUMN_SET_DWELL_TIME, 0.0}, {msg::COLUMN_SET_AVERAGING, 2.5}, {msg::COLUMN_SET_STREAMING, 7}}) {
    msg::ColumnCommand cmd;
    cmd.kind(kind);
    cmd.value(value);
    const Result<msg::ColumnReply> r = column.Call(cmd, 10s);
    ASSERT_FALSE(r.ok()) << "kind " << kind << " value " << value;
    EXPECT_EQ(r.status().code(), StatusCode::kRefused) << r.status().ToString();
  }
  // Nothing changed: a valid command's reply shows the old values elsewhere,
  // and no state sample was published by the refused ones.
  msg::ColumnState extra;
  EXPECT_FALSE(states->WaitTake(&extra, 200ms)) << "a refused command must not publish a state";
  msg::ColumnCommand ok;
  ok.kind(msg::COLUMN_SET_WORKING_DISTANCE);
  ok.value(9.9);
  const Result<msg::ColumnReply> r = column.Call(ok, 10s);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_DOUBLE_EQ(r->state().working_distance_mm(), 9.9);
  EXPECT_DOUBLE_EQ(r->state().magnification(), initial.magnification());
  EXPECT_DOUBLE_EQ(r->state().dwell_time_us(), initial.dwell_time_us());
  EXPECT_EQ(r->state().frame_averaging(), initial.frame_averaging());
  msg::ColumnState after;
  ASSERT_TRUE(states->WaitTake(&after, 10s));
  EXPECT_DOUBLE_EQ(after.working_distance_mm(), 9.9);
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
}

TEST(ImagingService, FramesAreTakenAtThePublishedStagePose) {
  ServiceTest t;
  auto& imaging = t.Start("imaging", kArgs);
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  // Stand in for semvs-stage: publish its state (device 0) at a known pose.
  auto stage = t.participant().MakeWriter<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  ASSERT_TRUE(stage->WaitForMatch(1, 10s)) << imaging.Log();
  Pose6 pose;
  pose.x_um = 12.5;
  pose.z_um = 40;
  pose.rz_rad = 0.01;
  msg::StageState s;
  s.device_id(0);
  s.pose(dds::ToMsg(pose));
  ASSERT_TRUE(stage->Write(s));
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  // The state sample and the grab request travel on different topics: grab
  // until a frame reports the published pose (bounded number of tries).
  bool seen = false;
  for (int attempt = 0; attempt < 20 && !seen; ++attempt) {
    msg::GrabRequest req;
    req.count(1);
    uint64_t id = 0;
    ASSERT_TRUE(grab.Call(req, 10s, &id).ok());
    const std::optional<msg::Frame> f = WaitFrame(*frames, id, 10s);
    ASSERT_TRUE(f.has_value()) << imaging.Log();
    ASSERT_TRUE(f->stage_pose_known());
    const Pose6 got = dds::FromMsg(f->stage_pose());
    seen = got.x_um == pose.x_um && got.z_um == pose.z_um && got.rz_rad == pose.rz_rad;
  }
  EXPECT_TRUE(seen) << "the imaging service follows rt/semvs/stage/state";
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
}

TEST(ImagingService, StreamingPublishesFramesUntilSwitchedOff) {
  ServiceTest t;
  auto& imaging = t.Start("imaging", kArgs);
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  CommandClient column(t.participant(), dds::topics::kImagingCommand);
  msg::ColumnCommand on;
  on.kind(msg::COLUMN_SET_STREAMING);
  on.value(1);
  const Result<msg::ColumnReply> r = column.Call(on, 10s);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->state().streaming());
  for (int i = 0; i < 3; ++i) {
    const std::optional<msg::Frame> f = WaitFrame(*frames, 0, 10s);
    ASSERT_TRUE(f.has_value()) << "streamed frame " << i << imaging.Log();
    EXPECT_EQ(f->request_id(), 0u);
  }
  msg::ColumnCommand off = on;
  off.value(0);
  const Result<msg::ColumnReply> r2 = column.Call(off, 10s);
  ASSERT_TRUE(r2.ok()) << r2.status().ToString();
  EXPECT_FALSE(r2->state().streaming());
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
}

// At stream_max_hz 1000 every frame takes longer to render than the stream
// period: commands and grabs must still be served between frames (a Tick that
// started the next frame itself before returning never gave the dispatcher
// back, so no command was answered while streaming: found under ASan).
TEST(ImagingService, CommandsAreServedWhileStreamingFasterThanFramesRender) {
  ServiceTest t;
  std::vector<std::string> args = kArgs;
  args.insert(args.end(), {"--set", "stream_max_hz=1000"});
  auto& imaging = t.Start("imaging", args);
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  CommandClient column(t.participant(), dds::topics::kImagingCommand);
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  msg::ColumnCommand on;
  on.kind(msg::COLUMN_SET_STREAMING);
  on.value(1);
  const Result<msg::ColumnReply> r = column.Call(on, 10s);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(WaitFrame(*frames, 0, 10s).has_value()) << "streamed frame " << i;

  msg::ColumnCommand dwell;
  dwell.kind(msg::COLUMN_SET_DWELL_TIME);
  dwell.value(r->state().dwell_time_us());
  const Result<msg::ColumnReply> r_dwell = column.Call(dwell, 10s);
  ASSERT_TRUE(r_dwell.ok()) << "a command while streaming: " << r_dwell.status().ToString() << imaging.Log();
  msg::GrabRequest req;
  req.count(1);
  uint64_t id = 0;
  const Result<msg::ColumnReply> accepted = grab.Call(req, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << "a grab while streaming: " << accepted.status().ToString();
  const Result<msg::ColumnReply> done = grab.WaitReply(id, 10s);
  ASSERT_TRUE(done.ok()) << "the grab done while streaming: " << done.status().ToString();
  EXPECT_EQ(done->status().code(), msg::REPLY_OK);  // sent once its frame is published

  msg::ColumnCommand off = on;
  off.value(0);
  const Result<msg::ColumnReply> r_off = column.Call(off, 10s);
  ASSERT_TRUE(r_off.ok()) << r_off.status().ToString();
  EXPECT_FALSE(r_off->state().streaming());
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
}

TEST(ImagingService, RealtimePacingTakesAtLeastTheScanTime) {
  ServiceTest t;
  auto& imaging = t.Start("imaging", {"--scenario", "thesis-sem-1000x", "--set", "pacing=realtime"});
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  msg::GrabRequest req;
  req.count(2);
  uint64_t id = 0;
  const auto t0 = dds::Clock::now();
  const Result<msg::ColumnReply> accepted = grab.Call(req, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  const double frame_s = accepted->state().frame_time_s();
  EXPECT_NEAR(frame_s, (3.3 * 512 + 20) * 512 * 1e-6, 1e-9);
  ASSERT_TRUE(WaitFrame(*frames, id, 20s).has_value()) << imaging.Log();
  ASSERT_TRUE(WaitFrame(*frames, id, 20s).has_value()) << imaging.Log();
  const double elapsed_s = std::chrono::duration<double>(dds::Clock::now() - t0).count();
  // A lower bound only: a loaded machine can only make it slower.
  EXPECT_GE(elapsed_s, 2 * frame_s) << "two frames at the medium scan speed";
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
}

TEST(ImagingService, BadGrabCountIsRefused) {
  ServiceTest t;
  auto& imaging = t.Start("imaging", kArgs);
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  msg::GrabRequest req;
  req.count(0);
  const Result<msg::ColumnReply> r = grab.Call(req, 10s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
}

TEST(ImagingService, UnknownScenarioFailsToConfigure) {
  ServiceTest t;
  auto& imaging = t.Start("imaging", {"--scenario", "no-such-scenario"});
  EXPECT_EQ(imaging.Wait(20s), 2) << "bad option refused at configure: exit code 2\n" << imaging.Log();
}

}  // namespace
}  // namespace semvs::testing
