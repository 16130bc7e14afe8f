// Service-level tests of semvs-tracker: a real process on a private domain;
// the test publishes frames and requests and checks what crosses the wire,
// waiting with timeouts (never sleeps).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using namespace std::chrono_literals;
using TrackerClient = dds::Client<msg::TrackerRequest, msg::TrackerReply>;

// A wide seeded texture; frames are 320x320 windows of it.
cv::Mat Canvas() {
  cv::RNG rng(5);
  cv::Mat n(320, 640, CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
  cv::GaussianBlur(n, n, cv::Size(), 2.0, 2.0, cv::BORDER_REFLECT);
  cv::Mat out;
  cv::normalize(n, out, 20, 235, cv::NORM_MINMAX);
  out.convertTo(out, CV_8U);
  return out;
}

Frame Window(const cv::Mat& canvas, int x0, uint64_t seq) {
  Frame f;
  f.image = canvas(cv::Rect(x0, 0, 320, 320)).clone();
  f.seq = seq;
  f.stamp_s = 0.25 * seq;
  f.pixel_size_um = 0.223;
  f.magnification = 1000;
  f.working_distance_mm = 10;
  f.dwell_time_us = 1;
  return f;
}

class TrackerServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    tracker_ = &t_.Start("tracker");
    ASSERT_TRUE(t_.WaitHealthy("tracker")) << tracker_->Log();
    frames_ = t_.participant().MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    states_ = t_.participant().MakeReader<msg::TrackerState>(dds::topics::kTrackerState, dds::qos::kImageReliable);
    ASSERT_TRUE(frames_->WaitForMatch(1, 10s)) << tracker_->Log();
    ASSERT_TRUE(states_->WaitForMatch(1, 10s)) << tracker_->Log();
    client_ = std::make_unique<TrackerClient>(t_.participant(), dds::topics::kTrackerRequest);
  }
  void TearDown() override { EXPECT_EQ(tracker_->Stop(), 0) << tracker_->Log(); }

  void Send(const Frame& f) { ASSERT_TRUE(frames_->Write(dds::ToMsg(f))); }
  // The state of frame `seq` (earlier ones skipped); nullopt on timeout.
  std::optional<msg::TrackerState> StateOf(uint64_t seq) {
    const auto deadline = dds::Clock::now() + 15s;
    msg::TrackerState s;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
      if (left.count() <= 0 || !states_->WaitTake(&s, left)) return std::nullopt;
      if (s.frame_seq() == seq) return s;
    }
  }
  // Sets the template; until the service has seen a frame it refuses with
  // "no frame received yet", so the request is repeated (each call waits on
  // its reply) up to a deadline.
  Result<msg::TrackerReply> SetTemplate(msg::TrackerRequest r) {
    const auto deadline = dds::Clock::now() + 15s;
    while (true) {
      auto rep = client_->Call(r, 5s);
      if (rep.ok() || rep.status().message().find("no frame received yet") == std::string::npos ||
          dds::Clock::now() > deadline)
        return rep;
    }
  }

  ServiceTest t_;
  Process* tracker_ = nullptr;
  std::unique_ptr<dds::Writer<msg::Frame>> frames_;
  std::unique_ptr<dds::Reader<msg::TrackerState>> states_;
  std::unique_ptr<TrackerClient> client_;
};

msg::TrackerRequest Request(msg::TrackMethod method, msg::TrackWarp warp, uint32_t x, uint32_t y, uint32_t w,
                            uint32_t h) {
  msg::TrackerRequest r;
  r.track_method(method);
  r.track_warp(warp);
  r.roi_x(x);
  r.roi_y(y);
  r.roi_width(w);
  r.roi_height(h);
  return r;
}

TEST_F(TrackerServiceTest, TemplateSetThenFramesInStatesOutWithFrameIds) {
  const cv::Mat canvas = Canvas();
  Send(Window(canvas, 100, 500));
  auto rep = SetTemplate(Request(msg::TRACK_METHOD_SSD, msg::TRACK_WARP_RIGID, 96, 96, 128, 128));
  ASSERT_TRUE(rep.ok()) << rep.status().ToString() << tracker_->Log();
  EXPECT_EQ(rep->status().code(), msg::REPLY_OK);
  // The template sits at x = 96..223 of window 100: its centre at 159.5.
  for (int k = 1; k <= 5; ++k) {
    const uint64_t seq = 500 + k;
    Send(Window(canvas, 100 + 3 * k, seq));  // the content moves 3 px left per frame
    auto s = StateOf(seq);
    ASSERT_TRUE(s.has_value()) << "no state for frame " << seq << tracker_->Log();
    EXPECT_EQ(s->status(), msg::TRACK_OK);
    EXPECT_EQ(s->track_warp(), msg::TRACK_WARP_RIGID);
    ASSERT_EQ(s->warp().size(), 3u);  // theta, tx, ty
    EXPECT_NEAR(s->warp()[1], 159.5 - 3 * k, 0.05) << "frame " << seq;
    EXPECT_NEAR(s->warp()[2], 159.5, 0.05);
    EXPECT_GT(s->quality(), 0.95);
    ASSERT_EQ(s->pose_std().size(), 6u);
    // Stage +x moves the image right: the content moving left is -x, 3 px = 0.669 um per frame.
    EXPECT_NEAR(s->pose().x_um(), -3 * k * 0.223, 0.02);
  }
}

TEST_F(TrackerServiceTest, RefusesBadTemplateAndReportsLoss) {
  const cv::Mat canvas = Canvas();
  Send(Window(canvas, 0, 1));
  auto outside = SetTemplate(Request(msg::TRACK_METHOD_ZNCC, msg::TRACK_WARP_RIGID, 300, 300, 128, 128));
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(outside.status().code(), StatusCode::kRefused);
  EXPECT_NE(outside.status().message().find("ROI"), std::string::npos) << outside.status().message();
  auto bad_method = SetTemplate(Request(static_cast<msg::TrackMethod>(17), msg::TRACK_WARP_RIGID, 0, 0, 64, 64));
  ASSERT_FALSE(bad_method.ok());
  EXPECT_NE(bad_method.status().message().find("unknown track_method"), std::string::npos)
      << bad_method.status().message();
  auto refused_warp = SetTemplate(Request(msg::TRACK_METHOD_UNSET, static_cast<msg::TrackWarp>(42), 0, 0, 64, 64));
  ASSERT_FALSE(refused_warp.ok());
  EXPECT_NE(refused_warp.status().message().find("unknown track_warp"), std::string::npos)
      << refused_warp.status().message();
  // UNSET: the service's defaults (defocus, rigid), named in the reply.
  auto defaults = SetTemplate(Request(msg::TRACK_METHOD_UNSET, msg::TRACK_WARP_UNSET, 64, 64, 96, 96));
  ASSERT_TRUE(defaults.ok()) << defaults.status().ToString();
  EXPECT_NE(defaults->status().message().find("defocus"), std::string::npos) << defaults->status().message();
  EXPECT_NE(defaults->status().message().find("rigid"), std::string::npos) << defaults->status().message();
  auto ok = SetTemplate(Request(msg::TRACK_METHOD_ZNCC, msg::TRACK_WARP_AFFINE, 64, 64, 96, 96));
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  // A blank frame: the track is lost, and the state says so with its frame id.
  Frame blank = Window(canvas, 0, 2);
  blank.image.setTo(cv::Scalar(128));
  Send(blank);
  auto s = StateOf(2);
  ASSERT_TRUE(s.has_value()) << tracker_->Log();
  EXPECT_EQ(s->status(), msg::TRACK_LOST);
  // Back on the texture: re-acquired.
  Send(Window(canvas, 0, 3));
  auto back = StateOf(3);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->status(), msg::TRACK_OK);
}

}  // namespace
}  // namespace semvs::testing
