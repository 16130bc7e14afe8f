// Service-level tests of semvs-servo: a real process on a private domain.
// The desired image is set by request, frames go in on the imaging topic and
// one ServoOutput per frame comes back, tagged with the frame's seq.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <optional>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs {
namespace {

using namespace std::chrono_literals;
using ServoClient = dds::Client<msg::ServoRequest, msg::ServoReply>;

constexpr int kSize = 128;
constexpr double kPixelUm = 0.5;

// A seeded, band-limited texture, shifted by (dx_px, dy_px): mono8.
Frame Texture(uint64_t seq, double dx_px, double dy_px, int size = kSize) {
  cv::Mat big(size + 64, size + 64, CV_32F);
  cv::RNG rng(42);
  rng.fill(big, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(big, big, cv::Size(0, 0), 2.0);
  cv::normalize(big, big, 40, 215, cv::NORM_MINMAX);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, dx_px - 32, 0, 1, dy_px - 32);
  cv::Mat out;
  cv::warpAffine(big, out, M, cv::Size(size, size), cv::INTER_CUBIC);
  Frame f;
  out.convertTo(f.image, CV_8U);
  f.seq = seq;
  f.pixel_size_um = kPixelUm;
  f.magnification = 1000;
  return f;
}

std::optional<msg::ServoOutput> WaitOutput(dds::Reader<msg::ServoOutput>& r, uint64_t frame_seq) {
  const auto deadline = dds::Clock::now() + 10s;
  msg::ServoOutput o;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
    if (left.count() <= 0 || !r.WaitTake(&o, left)) return std::nullopt;
    if (o.frame_seq() == frame_seq) return o;
  }
}

class ServoServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    proc_ = &t_.Start("servo", {"--set", "dof_mask=35"});  // vx, vy, wz: a planar texture
    ASSERT_TRUE(t_.WaitHealthy("servo")) << proc_->Log();
    client_ = std::make_unique<ServoClient>(t_.participant(), dds::topics::kServoRequest);
    frames_ = t_.participant().MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    outputs_ = t_.participant().MakeReader<msg::ServoOutput>(dds::topics::kServoOutput, dds::qos::kImageReliable);
    ASSERT_TRUE(frames_->WaitForMatch(1, 10s));
    ASSERT_TRUE(outputs_->WaitForMatch(1, 10s));
  }
  void SetDesired() {
    msg::ServoRequest req;
    req.kind(msg::SERVO_SET_DESIRED);
    req.use_frame(true);
    req.desired(dds::ToMsg(Texture(1, 0, 0)));
    auto rep = client_->Call(req, 10s);
    ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  }

  testing::ServiceTest t_;
  Process* proc_ = nullptr;
  std::unique_ptr<ServoClient> client_;
  std::unique_ptr<dds::Writer<msg::Frame>> frames_;
  std::unique_ptr<dds::Reader<msg::ServoOutput>> outputs_;
};

TEST_F(ServoServiceTest, FramesInTwistsOutWithMatchingFrameIds) {
  SetDesired();
  // The desired state is latched (transient local) for late joiners.
  auto desired_reader = t_.participant().MakeReader<msg::ServoDesired>(dds::topics::kServoDesired, dds::qos::kState);
  msg::ServoDesired d;
  bool set = false;
  const auto deadline = dds::Clock::now() + 10s;
  while (!set && dds::Clock::now() < deadline)
    if (desired_reader->WaitTake(&d, 2s) && d.is_set()) set = true;
  ASSERT_TRUE(set);
  EXPECT_EQ(d.width(), uint32_t(kSize));

  for (uint64_t seq : {11u, 12u, 13u}) {
    const double dx = 0.5 * double(seq - 10);  // 0.5, 1.0, 1.5 px to the right
    ASSERT_TRUE(frames_->Write(dds::ToMsg(Texture(seq, dx, 0))));
    auto out = WaitOutput(*outputs_, seq);
    ASSERT_TRUE(out) << "no output for frame " << seq << "\n" << proc_->Log();
    EXPECT_EQ(out->status(), msg::REPLY_OK) << out->message();
    EXPECT_EQ(out->dof_mask(), 35);
    // Image content moved +u (stage +x with the default cM_F): drive back, -x.
    EXPECT_LT(out->twist().vx_um_s(), 0) << seq;
    EXPECT_GT(std::fabs(out->twist().vx_um_s()), 5 * std::fabs(out->twist().vy_um_s()));
    EXPECT_GT(out->error_mean_abs(), 0);
    EXPECT_GT(out->compute_ms(), 0) << "the servo reports its own compute per frame";
    EXPECT_LT(out->compute_ms(), out->frame_path_ms() + 1e4);
    EXPECT_EQ(out->singular_values().size(), 3u);
  }
  EXPECT_EQ(proc_->Stop(), 0) << proc_->Log();
}

TEST_F(ServoServiceTest, WrongSizeFrameGivesAnErrorAndNoTwist) {
  SetDesired();
  ASSERT_TRUE(frames_->Write(dds::ToMsg(Texture(77, 1, 0, kSize + 16))));
  auto out = WaitOutput(*outputs_, 77);
  ASSERT_TRUE(out) << proc_->Log();
  EXPECT_EQ(out->status(), msg::REPLY_ERROR);
  EXPECT_NE(out->message().find("differs from the desired"), std::string::npos) << out->message();
  EXPECT_EQ(out->dof_mask(), 0);
  EXPECT_EQ(out->twist().vx_um_s(), 0.0);
  EXPECT_EQ(out->twist().wz_rad_s(), 0.0);
  // The service is still serving: a good frame afterwards gets a twist.
  ASSERT_TRUE(frames_->Write(dds::ToMsg(Texture(78, 1, 0))));
  auto good = WaitOutput(*outputs_, 78);
  ASSERT_TRUE(good) << proc_->Log();
  EXPECT_EQ(good->status(), msg::REPLY_OK);
  EXPECT_EQ(proc_->Stop(), 0) << proc_->Log();
}

TEST_F(ServoServiceTest, BadRequestsAreRefused) {
  msg::ServoRequest req;
  req.kind(msg::SERVO_SET_GAINS);
  req.gain(-1);
  auto rep = client_->Call(req, 10s);
  ASSERT_FALSE(rep.ok());
  EXPECT_EQ(rep.status().code(), StatusCode::kRefused);
  req.kind(msg::SERVO_SET_LAW);
  req.law(static_cast<msg::ServoLaw>(7));  // no such enumerator on the wire
  rep = client_->Call(req, 10s);
  EXPECT_EQ(rep.status().code(), StatusCode::kRefused);
  req.law(msg::SERVO_LAW_GN);
  req.jacobian(static_cast<msg::ServoJacobian>(9));
  rep = client_->Call(req, 10s);
  EXPECT_EQ(rep.status().code(), StatusCode::kRefused);
  // UNSET keeps the service's law and Jacobian (lm at desired by default).
  req.law(msg::SERVO_LAW_UNSET);
  req.jacobian(msg::SERVO_JACOBIAN_UNSET);
  rep = client_->Call(req, 10s);
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  EXPECT_NE(rep->status().message().find("law lm (L at desired)"), std::string::npos) << rep->status().message();
  // A texture-less desired image is refused too.
  req.kind(msg::SERVO_SET_DESIRED);
  req.use_frame(true);
  Frame flat = Texture(5, 0, 0);
  flat.image.setTo(100);
  req.desired(dds::ToMsg(flat));
  rep = client_->Call(req, 10s);
  EXPECT_EQ(rep.status().code(), StatusCode::kRefused);
  // Valid gains and law are accepted.
  req.kind(msg::SERVO_SET_GAINS);
  req.gain(0.3);
  req.mu(1e-3);
  EXPECT_TRUE(client_->Call(req, 10s).ok());
  req.kind(msg::SERVO_SET_LAW);
  req.law(msg::SERVO_LAW_GN);
  req.jacobian(msg::SERVO_JACOBIAN_MEAN);
  req.dof_mask(35);
  rep = client_->Call(req, 10s);
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  EXPECT_NE(rep->status().message().find("law gn (L at mean)"), std::string::npos) << rep->status().message();
  // A law with an UNSET Jacobian keeps the Jacobian (mean, set just now).
  req.law(msg::SERVO_LAW_LM);
  req.jacobian(msg::SERVO_JACOBIAN_UNSET);
  rep = client_->Call(req, 10s);
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  EXPECT_NE(rep->status().message().find("law lm (L at mean)"), std::string::npos) << rep->status().message();
  EXPECT_EQ(proc_->Stop(), 0) << proc_->Log();
}

// A refused hand-eye result (issue 19, found by the DDS fuzz peer) degrades
// the servo but leaves it serving: it used to publish HEALTH_ERROR, so one bad
// sample from any participant made the servo unhealthy and every run refused.
TEST(ServoHandEye, RefusedResultDegradesButKeepsTheServoHealthy) {
  testing::ServiceTest t;
  Process& p = t.Start("servo", {"--set", "camera_T_stage=calibrated"});
  ASSERT_TRUE(t.WaitHealthy("servo")) << p.Log();
  auto w = t.participant().MakeWriter<msg::HandEyeResult>(dds::topics::kCalibrationHandEye, dds::qos::kState);
  ASSERT_TRUE(w->WaitForMatch(1, 10s));
  msg::HandEyeResult bad;
  bad.valid(true);  // camera_R_stage all zero: not a rotation
  ASSERT_TRUE(w->Write(bad));
  const auto deadline = dds::Clock::now() + 20s;
  std::optional<msg::Health> seen;
  while (!seen && dds::Clock::now() < deadline) {
    const auto snap = t.health().Snapshot();
    const auto it = snap.find("servo");
    if (it != snap.end() && it->second.last.message().find("hand-eye result refused") != std::string::npos)
      seen = it->second.last;
    else
      t.health().WaitForChange(500ms);
  }
  ASSERT_TRUE(seen.has_value()) << p.Log();
  EXPECT_EQ(seen->level(), msg::HEALTH_DEGRADED);
  EXPECT_TRUE(t.health().IsHealthy("servo"));
  EXPECT_TRUE(p.Running());
}

}  // namespace
}  // namespace semvs
