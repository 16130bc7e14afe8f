// Service-level tests of semvs-dfd: a real process on a private domain; the
// test publishes frames and requests and waits on what crosses the wire, with
// timeouts (never sleeps).
#include <algorithm>
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <functional>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using namespace std::chrono_literals;
using DfdClient = dds::Client<msg::DfdRequest, msg::DfdReply>;

cv::Mat Texture(uint64_t seed, double blur_px) {
  cv::RNG rng(seed);
  cv::Mat n(256, 256, CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
  cv::GaussianBlur(n, n, cv::Size(), 0.8, 0.8, cv::BORDER_REFLECT);
  cv::Scalar mean, sd;
  cv::meanStdDev(n, mean, sd);
  n = (n - mean[0]) * (40.0 / sd[0]) + 128.0;
  if (blur_px > 0) cv::GaussianBlur(n, n, cv::Size(), blur_px, blur_px, cv::BORDER_REFLECT);
  cv::Mat out;
  n.convertTo(out, CV_8U);
  return out;
}

Frame MakeFrame(const cv::Mat& image, uint64_t seq) {
  Frame f;
  f.image = image;
  f.seq = seq;
  f.stamp_s = 0.1 * seq;
  f.pixel_size_um = 0.223;
  f.magnification = 1000;
  f.working_distance_mm = 10;
  f.dwell_time_us = 3.3;
  return f;
}

class DfdServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dfd_ = &t_.Start("dfd", {"--set", "prefilter=none"});
    ASSERT_TRUE(t_.WaitHealthy("dfd")) << dfd_->Log();
    frames_ = t_.participant().MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    estimates_ = t_.participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate,
                                                                     dds::qos::kImageReliable);
    ASSERT_TRUE(frames_->WaitForMatch(1, 10s)) << dfd_->Log();
    ASSERT_TRUE(estimates_->WaitForMatch(1, 10s)) << dfd_->Log();
  }
  void TearDown() override { EXPECT_EQ(dfd_->Stop(), 0) << dfd_->Log(); }

  void Send(const cv::Mat& image, uint64_t seq) { ASSERT_TRUE(frames_->Write(dds::ToMsg(MakeFrame(image, seq)))); }
  // The estimate of frame `seq` (earlier ones are skipped); nullopt on timeout.
  std::optional<msg::SharpnessEstimate> EstimateOf(uint64_t seq) {
    const auto deadline = dds::Clock::now() + 15s;
    msg::SharpnessEstimate e;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
      if (left.count() <= 0 || !estimates_->WaitTake(&e, left)) return std::nullopt;
      if (e.frame_seq() == seq) return e;
    }
  }

  ServiceTest t_;
  Process* dfd_ = nullptr;
  std::unique_ptr<dds::Writer<msg::Frame>> frames_;
  std::unique_ptr<dds::Reader<msg::SharpnessEstimate>> estimates_;
};

TEST_F(DfdServiceTest, FrameInSharpnessOutWithTheFrameId) {
  Send(Texture(1, 1.0), 41);
  auto e = EstimateOf(41);
  ASSERT_TRUE(e.has_value()) << dfd_->Log();
  EXPECT_EQ(e->status(), msg::REPLY_OK) << e->message();
  EXPECT_EQ(e->function(), "tenengrad");
  EXPECT_GT(e->gradient_g(), 0);
  EXPECT_DOUBLE_EQ(e->value(), e->gradient_g());  // tenengrad is G
  EXPECT_EQ(e->roi_width(), 256u);
  EXPECT_FALSE(e->sigma_valid());
  EXPECT_FALSE(e->depth_valid());
}

TEST_F(DfdServiceTest, TextureLessFrameSaysNoFocusInformation) {
  Send(cv::Mat(256, 256, CV_8U, cv::Scalar(128)), 7);
  auto e = EstimateOf(7);
  ASSERT_TRUE(e.has_value()) << dfd_->Log();
  EXPECT_EQ(e->status(), msg::REPLY_REFUSED);
  EXPECT_EQ(e->message().rfind("no focus information", 0), 0u) << e->message();
  // The service stays up and serves the next frame.
  Send(Texture(2, 1.0), 8);
  auto next = EstimateOf(8);
  ASSERT_TRUE(next.has_value());
  EXPECT_EQ(next->status(), msg::REPLY_OK);
}

TEST_F(DfdServiceTest, ChooseFunctionAndRefuseUnknownNames) {
  DfdClient client(t_.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_SET_FUNCTION);
  r.function("brenner");
  auto ok = client.Call(r, 10s);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  r.function("laplace");
  auto bad = client.Call(r, 10s);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kRefused);
  EXPECT_NE(bad.status().message().find("unknown sharpness function"), std::string::npos);
  Send(Texture(3, 1.0), 12);
  auto e = EstimateOf(12);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->function(), "brenner");
}

TEST_F(DfdServiceTest, ReferenceThenSigmaOfABlurredFrame) {
  DfdClient client(t_.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_SET_REFERENCE);
  uint64_t id = 0;
  auto accepted = client.Call(r, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  EXPECT_EQ(accepted->status().code(), msg::REPLY_ACCEPTED);
  Send(Texture(4, 0.0), 20);  // becomes the reference
  auto done = client.WaitReply(id, 10s);
  ASSERT_TRUE(done.ok()) << done.status().ToString();
  EXPECT_EQ(done->status().code(), msg::REPLY_OK);
  Send(Texture(4, 2.0), 21);
  auto e = EstimateOf(21);
  ASSERT_TRUE(e.has_value());
  ASSERT_TRUE(e->sigma_valid()) << e->message();
  EXPECT_NEAR(e->sigma_px(), 2.0, 0.3);
  EXPECT_NE(e->dg_dz_per_um(), 0.0);  // σ known → analytic L_G
}

TEST_F(DfdServiceTest, ModelStateIsTransientLocalAndSweepsAreValidated) {
  auto model = t_.participant().MakeReader<msg::DfdModel>(dds::topics::kDfdModel, dds::qos::kState);
  msg::DfdModel m;
  ASSERT_TRUE(model->WaitTake(&m, 10s)) << "late joiner got no model state";
  EXPECT_FALSE(m.trained());
  DfdClient client(t_.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_TRAIN_SWEEP);
  r.z_from_um(0);
  r.z_to_um(-10);
  r.z_step_um(1);
  auto bad = client.Call(r, 10s);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kRefused);
}

// The whole chain: semvs-stage moves, semvs-imaging renders the sample where
// the stage is, semvs-dfd sweeps, trains and then publishes depth estimates.
TEST(DfdServiceChain, TrainingSweepThroughTheStageGivesDepth) {
  ServiceTest t;
  auto& stage = t.Start("stage");
  auto& imaging = t.Start("imaging", {"--set", "streaming=true", "--set", "pacing=fast"});
  auto& dfd = t.Start("dfd");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("dfd")) << dfd.Log();
  auto estimates = t.participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate,
                                                                      dds::qos::kImageReliable);
  auto model = t.participant().MakeReader<msg::DfdModel>(dds::topics::kDfdModel, dds::qos::kState);
  DfdClient client(t.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest ref;
  ref.kind(msg::DFD_SET_REFERENCE);
  uint64_t ref_id = 0;
  ASSERT_TRUE(client.Call(ref, 10s, &ref_id).ok());
  auto ref_done = client.WaitReply(ref_id, 30s);
  ASSERT_TRUE(ref_done.ok()) << ref_done.status().ToString() << dfd.Log();
  msg::DfdRequest sweep;
  sweep.kind(msg::DFD_TRAIN_SWEEP);
  sweep.z_from_um(-150);
  sweep.z_to_um(0);
  sweep.z_step_um(25);
  uint64_t id = 0;
  auto accepted = client.Call(sweep, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  EXPECT_EQ(accepted->status().code(), msg::REPLY_ACCEPTED);
  auto done = client.WaitReply(id, 150s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << "\n" << dfd.Log();
  EXPECT_EQ(done->status().code(), msg::REPLY_OK) << done->status().message();
  // The trained model is published (transient local: the latest is kept).
  msg::DfdModel m;
  bool trained = false;
  while (!trained && model->WaitTake(&m, 10s)) trained = m.trained();
  ASSERT_TRUE(trained);
  EXPECT_NEAR(m.best_focus_z_um(), 0.0, 25.0);
  // Back at the start pose (in focus): estimates now carry a depth. The
  // median of five frames, as a user would read a noisy per-frame figure.
  msg::SharpnessEstimate e;
  std::vector<double> depths;
  const auto deadline = dds::Clock::now() + 30s;
  while (depths.size() < 5 && dds::Clock::now() < deadline && estimates->WaitTake(&e, 10s))
    if (e.depth_valid()) depths.push_back(e.depth_um());
  ASSERT_EQ(depths.size(), 5u) << dfd.Log();
  std::sort(depths.begin(), depths.end());
  EXPECT_NEAR(depths[2], 0.0, 30.0) << "depths " << depths[0] << " .. " << depths[4] << ", best focus "
                                    << m.best_focus_z_um();
  EXPECT_EQ(dfd.Stop(), 0) << dfd.Log();
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

}  // namespace
}  // namespace semvs::testing
