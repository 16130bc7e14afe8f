// Service-level tests of the hand-eye calibration: real semvs-calibration,
// semvs-servo (and semvs-stage, semvs-imaging) processes on a private domain;
// waits are on replies and samples with timeouts, never sleeps.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>

#include "Calibration.h"
#include "CalibrationPubSubTypes.h"
#include "Servo.h"
#include "ServoPubSubTypes.h"
#include "semvs/common/pose.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs {
namespace {

using namespace std::chrono_literals;
using CalClient = dds::Client<msg::CalibrationRequest, msg::CalibrationReply>;
using ServoClient = dds::Client<msg::ServoRequest, msg::ServoReply>;

std::string FreshStore(const testing::ServiceTest& t) {
  const std::string path = t.log_dir() + "/calibration.json";
  std::filesystem::remove(path);
  std::filesystem::remove(t.log_dir() + "/calibration.hand_eye.json");
  return path;
}

bool LateJoinerHandEye(testing::ServiceTest& t, msg::HandEyeResult* out, std::chrono::milliseconds timeout) {
  auto reader = t.participant().MakeReader<msg::HandEyeResult>(dds::topics::kCalibrationHandEye, dds::qos::kState);
  return reader->WaitTake(out, timeout);
}

Result<msg::CalibrationReply> RequestHandEye(testing::ServiceTest& t, std::chrono::seconds timeout) {
  CalClient client(t.participant(), dds::topics::kCalibrationRequest);
  msg::CalibrationRequest req;
  req.hand_eye(true);
  uint64_t id = 0;
  auto accepted = client.Call(req, 20s, &id);
  if (!accepted.ok()) return accepted.status();
  return client.WaitReply(id, timeout);
}

// A seeded, band-limited texture whose content moved by (dx_px, dy_px).
Frame Texture(uint64_t seq, double dx_px, double dy_px) {
  constexpr int kSize = 128;
  cv::Mat big(kSize + 64, kSize + 64, CV_32F);
  cv::RNG rng(42);
  rng.fill(big, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(big, big, cv::Size(0, 0), 2.0);
  cv::normalize(big, big, 40, 215, cv::NORM_MINMAX);
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx_px - 32, 0, 1, dy_px - 32);
  cv::Mat out;
  cv::warpAffine(big, out, m, cv::Size(kSize, kSize), cv::INTER_CUBIC);
  Frame f;
  out.convertTo(f.image, CV_8U);
  f.seq = seq;
  f.pixel_size_um = 0.5;
  f.magnification = 1000;
  return f;
}

// Direction (deg, stage x-y plane) of the servo's translation command for an
// image content shift of +3 px along u; `want` must appear in the reply to
// SET_DESIRED (the servo says where its cM_F came from).
double ServoTwistAngleDeg(testing::ServiceTest& t, Process& servo, const std::string& want) {
  ServoClient client(t.participant(), dds::topics::kServoRequest);
  auto frames = t.participant().MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  auto outputs = t.participant().MakeReader<msg::ServoOutput>(dds::topics::kServoOutput, dds::qos::kImageReliable);
  EXPECT_TRUE(frames->WaitForMatch(1, 10s) && outputs->WaitForMatch(1, 10s)) << servo.Log();
  msg::ServoRequest req;
  req.kind(msg::SERVO_SET_DESIRED);
  req.use_frame(true);
  req.desired(dds::ToMsg(Texture(1, 0, 0)));
  // The hand-eye sample reaches the servo asynchronously (transient local):
  // set the desired image until its reply names the calibrated transform.
  std::string said;
  const auto deadline = dds::Clock::now() + 20s;
  while (dds::Clock::now() < deadline) {
    auto rep = client.Call(req, 10s);
    if (!rep.ok()) {
      ADD_FAILURE() << rep.status().ToString() << servo.Log();
      return NAN;
    }
    said = rep->status().message();
    if (said.find(want) != std::string::npos) break;
  }
  EXPECT_NE(said.find(want), std::string::npos) << said;
  EXPECT_TRUE(frames->Write(dds::ToMsg(Texture(7, 3, 0))));
  msg::ServoOutput o;
  const auto until = dds::Clock::now() + 10s;
  while (dds::Clock::now() < until) {
    if (!outputs->WaitTake(&o, 2s)) continue;
    if (o.frame_seq() != 7) continue;
    EXPECT_EQ(o.status(), msg::REPLY_OK) << o.message();
    return std::atan2(o.twist().vy_um_s(), o.twist().vx_um_s()) * kRadToDeg;
  }
  ADD_FAILURE() << "no servo output for frame 7\n" << servo.Log();
  return NAN;
}

// The calibration service (sim backend, a scene with a 2.5° camera-to-stage
// rotation) publishes the hand-eye result, keeps it for late joiners and
// across a restart; a servo started afterwards builds its desired image with
// it, so its stage command turns by the calibrated rotation against a servo
// told to use the nominal transform.
TEST(HandEyeService, SimResultPublishedKeptAndUsedByTheServo) {
  testing::ServiceTest t;
  const std::vector<std::string> args = {"--backend", "sim", "--store", FreshStore(t), "--set",
                                         "hand_eye_scenario=handeye-sem-1000x"};
  auto& cal = t.Start("calibration", args);
  ASSERT_TRUE(t.WaitHealthy("calibration")) << cal.Log();
  auto done = RequestHandEye(t, 180s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << cal.Log();
  ASSERT_EQ(done->status().code(), msg::REPLY_OK) << done->status().message();
  const msg::HandEyeResult& he = done->hand_eye();
  EXPECT_TRUE(he.valid());
  // The scenario's error: rz 2.5°, rx 0.6°, ry −0.4° (read here only to check).
  EXPECT_NEAR(he.error_rz_rad() * kRadToDeg, 2.5, 0.1);
  EXPECT_NEAR(he.error_rx_rad() * kRadToDeg, 0.6, 0.1);
  EXPECT_NEAR(he.error_ry_rad() * kRadToDeg, -0.4, 0.1);
  EXPECT_GE(he.moves_used(), 9u);
  EXPECT_GT(he.rotation_sigma_rad()[2], 0);
  EXPECT_NEAR(he.px_per_um_x(), 0.0092391 * 1000 * 512 / 1024.0, 0.01);

  msg::HandEyeResult late;
  ASSERT_TRUE(LateJoinerHandEye(t, &late, 10s));
  EXPECT_DOUBLE_EQ(late.error_rz_rad(), he.error_rz_rad());
  EXPECT_EQ(cal.Stop(), 0) << cal.Log();
  auto& again = t.Start("calibration", args);
  ASSERT_TRUE(t.WaitHealthy("calibration")) << again.Log();
  msg::HandEyeResult after;
  ASSERT_TRUE(LateJoinerHandEye(t, &after, 10s)) << again.Log();
  EXPECT_DOUBLE_EQ(after.error_rz_rad(), he.error_rz_rad());

  auto& servo_cal = t.Start("servo", {"--set", "dof_mask=35"});
  ASSERT_TRUE(t.WaitHealthy("servo")) << servo_cal.Log();
  const double a_cal = ServoTwistAngleDeg(t, servo_cal, "calibrated");
  EXPECT_EQ(servo_cal.Stop(), 0) << servo_cal.Log();
  auto& servo_nom = t.Start("servo", {"--set", "dof_mask=35", "--set", "camera_T_stage=nominal"});
  ASSERT_TRUE(t.WaitHealthy("servo")) << servo_nom.Log();
  const double a_nom = ServoTwistAngleDeg(t, servo_nom, "nominal");
  EXPECT_EQ(servo_nom.Stop(), 0) << servo_nom.Log();
  // Content moved +u: drive back along −x (nominal), turned by the rotation.
  EXPECT_NEAR(std::abs(a_nom), 180.0, 1.0) << a_nom;
  double turn = a_cal - a_nom;
  turn = std::remainder(turn, 360.0);
  EXPECT_NEAR(std::abs(turn), 2.5, 0.3) << "calibrated " << a_cal << " nominal " << a_nom;
  EXPECT_EQ(again.Stop(), 0) << again.Log();
}

TEST(HandEyeService, TexturelessSceneRefusedAndNothingPublished) {
  testing::ServiceTest t;
  auto& cal = t.Start("calibration",
                      {"--backend", "sim", "--store", FreshStore(t), "--set", "hand_eye_scenario=textureless"});
  ASSERT_TRUE(t.WaitHealthy("calibration")) << cal.Log();
  auto done = RequestHandEye(t, 120s);
  ASSERT_FALSE(done.ok());
  EXPECT_EQ(done.status().code(), StatusCode::kRefused) << done.status().ToString();
  EXPECT_NE(done.status().message().find("at least 6"), std::string::npos) << done.status().message();
  EXPECT_NE(done.status().message().find("no texture"), std::string::npos) << done.status().message();
  msg::HandEyeResult none;
  EXPECT_FALSE(LateJoinerHandEye(t, &none, 1500ms));  // bounded wait for an absence
  EXPECT_EQ(cal.Stop(), 0) << cal.Log();
}

// Through the stage and imaging services (sim backends): relative moves on
// the stage topics, frames grabbed from imaging. Skipped when not built.
TEST(HandEyeService, DrivesStageAndImagingThroughTopics) {
  const std::string bin = testing::BinDir();
  if (!std::filesystem::exists(bin + "/semvs-stage") || !std::filesystem::exists(bin + "/semvs-imaging"))
    GTEST_SKIP() << "semvs-stage / semvs-imaging not built";
  testing::ServiceTest t;
  auto& stage = t.Start("stage");
  auto& imaging = t.Start("imaging", {"--scenario", "handeye-sem-1000x-rz5", "--set", "streaming=false"});
  auto& cal = t.Start("calibration", {"--backend", "topics", "--store", FreshStore(t)});
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("calibration")) << cal.Log();
  {
    dds::Client<msg::GrabRequest, msg::ColumnReply> grab(t.participant(), dds::topics::kImagingGrab);
    msg::GrabRequest g;
    g.count(1);
    auto r = grab.Call(g, 20s);
    ASSERT_TRUE(r.ok()) << "imaging answers grabs: " << r.status().ToString() << imaging.Log();
  }
  auto done = RequestHandEye(t, 300s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << cal.Log();
  ASSERT_EQ(done->status().code(), msg::REPLY_OK) << done->status().message() << cal.Log();
  EXPECT_NEAR(done->hand_eye().error_rz_rad() * kRadToDeg, -5.0, 0.1);
  EXPECT_NEAR(done->hand_eye().error_rx_rad() * kRadToDeg, -0.8, 0.1);
  EXPECT_NEAR(done->hand_eye().error_ry_rad() * kRadToDeg, 0.8, 0.1);
  msg::HandEyeResult late;
  ASSERT_TRUE(LateJoinerHandEye(t, &late, 10s));
  EXPECT_DOUBLE_EQ(late.error_rz_rad(), done->hand_eye().error_rz_rad());
  EXPECT_EQ(cal.Stop(), 0) << cal.Log();
}

}  // namespace
}  // namespace semvs
