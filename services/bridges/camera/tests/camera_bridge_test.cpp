// Service-level tests of semvs-bridge-camera against Aravis's GigE Vision
// camera simulator on 127.0.0.1, inside the test's private network namespace
// (tools/netns-run.sh). Real processes, real DDS, real GVCP/GVSP; every wait
// is on a sample, a reply, a health change or the camera's port, with a
// timeout.
//
// What the fake camera produces (Aravis 0.8's diagonal ramp, Mono8): pixel
// (x, y) of a frame = ((x + y + c) mod 255) * s, clipped to [0, 255], where c
// is the camera's frame counter and s = 1 + gain + log10(exposure_us / 1e4).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "fake_camera.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using namespace std::chrono_literals;
using GrabClient = dds::Client<msg::GrabRequest, msg::ColumnReply>;
using CommandClient = dds::Client<msg::ColumnCommand, msg::ColumnReply>;

std::string BridgeBinary() { return BinDir() + "/semvs-bridge-camera"; }

// The bridge on the fake camera at 127.0.0.1 (no discovery), step mode.
Process& StartBridge(ServiceTest& t, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"--camera", kFakeCameraAddress, "--set", "connect_timeout_s=10",
                                   "--set", "reconnect_period_s=0.2", "--set", "health_period_s=0.2"};
  args.insert(args.end(), extra.begin(), extra.end());
  return t.StartExecutable("imaging", BridgeBinary(), args);
}

std::optional<msg::Frame> WaitFrame(dds::Reader<msg::Frame>& r, uint64_t request_id, std::chrono::milliseconds timeout) {
  const auto deadline = dds::Clock::now() + timeout;
  msg::Frame f;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
    if (left.count() <= 0 || !r.WaitTake(&f, left)) return std::nullopt;
    if (f.request_id() == request_id) return f;
  }
}

// Checks the fake camera's ramp: every pixel against pixel (0, 0)'s counter.
// Returns the number of pixels that differ (0 for a frame of the fake camera).
int RampMismatches(const cv::Mat& img, double scale) {
  // c from the first row: find the counter whose ramp matches pixel (0..3, 0).
  int mismatches = -1;
  for (int c = 0; c < 255 && mismatches != 0; ++c) {
    int bad = 0;
    for (int y = 0; y < img.rows && bad < 10; ++y)
      for (int x = 0; x < img.cols && bad < 10; ++x) {
        const double v = std::clamp(static_cast<double>((x + y + c) % 255) * scale, 0.0, 255.0);
        if (std::abs(static_cast<int>(img.at<uint8_t>(y, x)) - static_cast<int>(v)) > 1) ++bad;
      }
    if (bad == 0) mismatches = 0;
  }
  return mismatches;
}

msg::ColumnReply GrabOk(GrabClient& grab, uint32_t count, uint64_t* id, const Process& bridge) {
  msg::GrabRequest req;
  req.count(count);
  const Result<msg::ColumnReply> accepted = grab.Call(req, 10s, id);
  EXPECT_TRUE(accepted.ok()) << accepted.status().ToString() << bridge.Log();
  if (accepted.ok()) {
    EXPECT_EQ(accepted->status().code(), msg::REPLY_ACCEPTED);
  }
  const Result<msg::ColumnReply> done = grab.WaitReply(*id, 20s);
  EXPECT_TRUE(done.ok()) << done.status().ToString() << bridge.Log();
  return done.ok() ? *done : msg::ColumnReply();
}

// Waits for a health sample of "imaging" at `level` (or timeout).
bool WaitHealthLevel(ServiceTest& t, msg::HealthLevel level, std::chrono::milliseconds timeout,
                     std::string* message = nullptr) {
  const auto deadline = dds::Clock::now() + timeout;
  while (dds::Clock::now() < deadline) {
    auto snap = t.health().Snapshot();
    auto it = snap.find("imaging");
    if (it != snap.end() && it->second.alive && it->second.last.level() == level) {
      if (message) *message = it->second.last.message();
      return true;
    }
    t.health().WaitForChange(200ms);
  }
  return false;
}

// Reads "key=N" from a health message (-1 when absent).
long long Counter(const std::string& text, const std::string& key) {
  const auto p = text.find(key + "=");
  return p == std::string::npos ? -1 : std::stoll(text.substr(p + key.size() + 1));
}

TEST(CameraBridge, DiscoversTheFirstCameraAndReportsItInTheState) {
  ServiceTest t;
  Process& cam = StartFakeCamera(t, "DISC1");
  ASSERT_TRUE(GvcpPortBound()) << cam.Log();
  // No camera id: the bridge opens the first camera discovery finds.
  Process& bridge = t.StartExecutable("imaging", BridgeBinary(), {"--set", "connect_timeout_s=15"});
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  auto states = t.participant().MakeReader<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
  msg::ColumnState s;
  ASSERT_TRUE(states->WaitTake(&s, 10s)) << bridge.Log();
  EXPECT_EQ(s.backend(), "aravis:Aravis-Fake-DISC1");
  EXPECT_EQ(s.width(), 512u);
  EXPECT_EQ(s.height(), 512u);
  EXPECT_FALSE(s.streaming());
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(CameraBridge, StepModeGrabsCarryTheFakeCamerasRampAndTheRequestId) {
  ServiceTest t;
  StartFakeCamera(t, "STEP1");
  Process& bridge = StartBridge(t);
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  uint64_t id = 0;
  const msg::ColumnReply done = GrabOk(grab, 3, &id, bridge);
  EXPECT_EQ(done.status().code(), msg::REPLY_OK) << done.status().message();
  double last_stamp = 0;
  for (int i = 0; i < 3; ++i) {
    const std::optional<msg::Frame> f = WaitFrame(*frames, id, 10s);
    ASSERT_TRUE(f.has_value()) << "frame " << i << bridge.Log();
    EXPECT_EQ(f->width(), 512u);
    EXPECT_EQ(f->height(), 512u);
    EXPECT_EQ(f->encoding(), "mono8");
    const Result<Frame> decoded = dds::FromMsg(*f);
    ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
    EXPECT_EQ(RampMismatches(decoded->image, 1.0), 0) << "frame " << i << " is not the fake camera's ramp";
    EXPECT_FALSE(f->stage_pose_known()) << "no stage on the domain";
    const double stamp = dds::ToSeconds(f->header().stamp());
    EXPECT_GT(stamp, last_stamp) << "camera stamps increase";
    EXPECT_NEAR(stamp, dds::ToSeconds(dds::NowTime()), 5.0) << "stamps are on the epoch";
    last_stamp = stamp;
  }
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(CameraBridge, RoiExposureAndGainReachTheCamera) {
  ServiceTest t;
  StartFakeCamera(t, "CONF1");
  Process& bridge = StartBridge(t, {"--set", "roi.x=16", "--set", "roi.y=8", "--set", "roi.width=256", "--set",
                                    "roi.height=128", "--set", "exposure_us=20000", "--set", "gain_db=0"});
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  auto states = t.participant().MakeReader<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
  msg::ColumnState s;
  ASSERT_TRUE(states->WaitTake(&s, 10s));
  EXPECT_EQ(s.width(), 256u);
  EXPECT_EQ(s.height(), 128u);
  EXPECT_DOUBLE_EQ(s.dwell_time_us(), 20000) << "the exposure the camera reports";
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  uint64_t id = 0;
  GrabOk(grab, 1, &id, bridge);
  const std::optional<msg::Frame> f = WaitFrame(*frames, id, 10s);
  ASSERT_TRUE(f.has_value()) << bridge.Log();
  EXPECT_EQ(f->width(), 256u);
  EXPECT_EQ(f->height(), 128u);
  EXPECT_DOUBLE_EQ(f->dwell_time_us(), 20000);
  const Result<Frame> decoded = dds::FromMsg(*f);
  ASSERT_TRUE(decoded.ok());
  // The fake camera brightens with exposure: s = 1 + log10(20000 / 10000).
  EXPECT_EQ(RampMismatches(decoded->image, 1.0 + std::log10(2.0)), 0);
  EXPECT_NE(RampMismatches(decoded->image, 1.0), 0) << "the exposure changed the pixels";

  // Exposure at run time through the column's dwell time.
  CommandClient column(t.participant(), dds::topics::kImagingCommand);
  msg::ColumnCommand cmd;
  cmd.kind(msg::COLUMN_SET_DWELL_TIME);
  cmd.value(10000);
  uint64_t cid = 0;
  const Result<msg::ColumnReply> accepted = column.Call(cmd, 10s, &cid);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  const Result<msg::ColumnReply> applied = column.WaitReply(cid, 10s);
  ASSERT_TRUE(applied.ok()) << applied.status().ToString();
  EXPECT_DOUBLE_EQ(applied->state().dwell_time_us(), 10000);
  GrabOk(grab, 1, &id, bridge);
  const std::optional<msg::Frame> g = WaitFrame(*frames, id, 10s);
  ASSERT_TRUE(g.has_value());
  const Result<Frame> back = dds::FromMsg(*g);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(RampMismatches(back->image, 1.0), 0) << "back to the unscaled ramp";
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(CameraBridge, Mono16CameraFramesAreMono16Frames) {
  ServiceTest t;
  StartFakeCamera(t, "M16");
  Process& bridge = StartBridge(t, {"--set", "pixel_format=Mono16"});
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  uint64_t id = 0;
  EXPECT_EQ(GrabOk(grab, 1, &id, bridge).status().code(), msg::REPLY_OK);
  const std::optional<msg::Frame> f = WaitFrame(*frames, id, 10s);
  ASSERT_TRUE(f.has_value()) << bridge.Log();
  EXPECT_EQ(f->encoding(), "mono16");
  EXPECT_EQ(f->step(), 2u * f->width());
  EXPECT_EQ(f->pixels().size(), 2u * 512u * 512u);
  const Result<Frame> decoded = dds::FromMsg(*f);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ(decoded->image.type(), CV_16UC1);
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(CameraBridge, SettingsOutsideTheCamerasRangeAreRefusedWithTheRange) {
  ServiceTest t;
  StartFakeCamera(t, "RANGE1");
  struct Case {
    std::string set, says;
  };
  for (const Case& c : std::vector<Case>{{"exposure_us=1e9", "exposure_us 1e+09 outside the camera's range"},
                                          {"gain_db=1000", "gain_db 1000 outside the camera's range"},
                                          {"roi.width=100000", "does not fit the camera's"},
                                          {"pixel_format=RGB8", "pixel_format 'RGB8' is not supported"}}) {
    Process& bridge = StartBridge(t, {"--set", c.set});
    EXPECT_EQ(bridge.Wait(30s), 2) << c.set << ": refused as bad input\n" << bridge.Log();
    EXPECT_NE(bridge.Log().find(c.says), std::string::npos) << c.set << "\n" << bridge.Log();
  }
  // At run time: an exposure outside the range is refused and changes nothing.
  Process& bridge = StartBridge(t);
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  CommandClient column(t.participant(), dds::topics::kImagingCommand);
  msg::ColumnCommand cmd;
  cmd.kind(msg::COLUMN_SET_DWELL_TIME);
  cmd.value(1e9);
  const Result<msg::ColumnReply> r = column.Call(cmd, 10s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
  EXPECT_NE(r.status().message().find("outside the camera's range"), std::string::npos) << r.status().message();
  cmd.kind(msg::COLUMN_SET_MAGNIFICATION);
  cmd.value(2);
  const Result<msg::ColumnReply> m = column.Call(cmd, 10s);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kRefused);
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(CameraBridge, StreamsWithoutLossAndServesGrabsFromTheStream) {
  ServiceTest t;
  StartFakeCamera(t, "STREAM1");
  Process& bridge = StartBridge(t, {"--set", "streaming=true", "--set", "frame_rate_hz=50"});
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  // 600 frames: the fake camera's 16-bit block ids (from 65000) wrap on the way.
  uint64_t first_seq = 0, last_seq = 0;
  int got = 0, ramp_bad = 0;
  const auto deadline = dds::Clock::now() + 60s;
  msg::Frame f;
  while (got < 600 && dds::Clock::now() < deadline) {
    if (!frames->WaitTake(&f, 5s)) break;
    if (f.request_id() != 0) continue;
    if (got == 0) first_seq = f.header().seq();
    else EXPECT_EQ(f.header().seq(), last_seq + 1) << "bridge frames in order, none missing on DDS";
    last_seq = f.header().seq();
    if (got % 50 == 0 && RampMismatches(dds::FromMsg(f)->image, 1.0) != 0) ++ramp_bad;
    ++got;
  }
  ASSERT_EQ(got, 600) << bridge.Log();
  EXPECT_EQ(ramp_bad, 0);
  EXPECT_GT(last_seq, first_seq);
  // A grab while streaming: the next frames carry its id.
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  uint64_t id = 0;
  const msg::ColumnReply done = GrabOk(grab, 2, &id, bridge);
  EXPECT_EQ(done.status().code(), msg::REPLY_OK);
  EXPECT_TRUE(done.state().streaming());
  ASSERT_TRUE(WaitFrame(*frames, id, 10s).has_value());
  std::string health;
  ASSERT_TRUE(WaitHealthLevel(t, msg::HEALTH_OK, 10s, &health));
  EXPECT_EQ(Counter(health, "lost_frames"), 0) << health;
  EXPECT_EQ(Counter(health, "lost_packets"), 0) << health;
  EXPECT_GE(Counter(health, "frames"), 600) << health;
  // Back to step mode: the stream stops.
  CommandClient column(t.participant(), dds::topics::kImagingCommand);
  msg::ColumnCommand cmd;
  cmd.kind(msg::COLUMN_SET_STREAMING);
  cmd.value(0);
  const Result<msg::ColumnReply> off = column.Call(cmd, 10s);
  ASSERT_TRUE(off.ok()) << off.status().ToString();
  EXPECT_FALSE(off->state().streaming());
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(CameraBridge, CameraKilledIsAFaultAndItsReturnARecovery) {
  ServiceTest t;
  Process* cam = &StartFakeCamera(t, "LOST1");
  Process& bridge = StartBridge(t, {"--set", "frame_timeout_ms=1000"});
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  uint64_t id = 0;
  EXPECT_EQ(GrabOk(grab, 1, &id, bridge).status().code(), msg::REPLY_OK);

  cam->Kill();
  ASSERT_GE(cam->Wait(5s), 0);
  ASSERT_TRUE(WaitGvcpPort(false, 5s));
  std::string why;
  ASSERT_TRUE(WaitHealthLevel(t, msg::HEALTH_ERROR, 20s, &why)) << bridge.Log();
  EXPECT_NE(why.find("camera lost"), std::string::npos) << why;
  msg::GrabRequest req;
  req.count(1);
  const Result<msg::ColumnReply> refused = grab.Call(req, 10s);
  ASSERT_FALSE(refused.ok()) << "a grab without a camera fails";
  EXPECT_NE(refused.status().message().find("camera"), std::string::npos) << refused.status().message();
  EXPECT_TRUE(bridge.Running()) << "the bridge stays up to reconnect\n" << bridge.Log();

  cam = &StartFakeCamera(t, "LOST1");
  ASSERT_TRUE(GvcpPortBound());
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  std::string health;
  ASSERT_TRUE(WaitHealthLevel(t, msg::HEALTH_OK, 10s, &health));
  EXPECT_GE(Counter(health, "reconnects"), 1) << health;
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  EXPECT_EQ(GrabOk(grab, 1, &id, bridge).status().code(), msg::REPLY_OK) << bridge.Log();
  ASSERT_TRUE(WaitFrame(*frames, id, 10s).has_value());
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
}

TEST(CameraBridge, FramesCarryTheStagePoseWhenAStageIsOnTheDomain) {
  ServiceTest t;
  StartFakeCamera(t, "POSE1");
  Process& stage = t.Start("stage", {"--set", "rate_hz=100"});
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  Process& bridge = StartBridge(t);
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  auto stage_states = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  msg::StageState ss;
  ASSERT_TRUE(stage_states->WaitTake(&ss, 10s));
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  // The bridge learns the pose from the stage's (transient local) state; under
  // load its reader may match a moment after it reports healthy, so the first
  // frames may still lack it. Within 10 s a frame must carry it.
  std::optional<msg::Frame> f;
  const auto deadline = dds::Clock::now() + 10s;
  while (dds::Clock::now() < deadline && !(f && f->stage_pose_known())) {
    uint64_t id = 0;
    GrabOk(grab, 1, &id, bridge);
    f = WaitFrame(*frames, id, 10s);
    ASSERT_TRUE(f.has_value());
  }
  EXPECT_TRUE(f->stage_pose_known()) << bridge.Log();
  EXPECT_NEAR(f->stage_pose().z_um(), ss.pose().z_um(), 1e-6) << "the stage is at rest";
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

}  // namespace
}  // namespace semvs::testing
