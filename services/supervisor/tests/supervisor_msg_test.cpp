// The supervisor adapter's IDL ↔ core conversions (service/supervisor_msg.cpp):
// UNSET enums mean "the service's", values outside the IDL's are refused,
// the messages' timings reach the loop and its status.
#include <gtest/gtest.h>

#include "semvs/common/check.h"
#include "service/supervisor_msg.h"

namespace semvs::supervisor {
namespace {

TEST(SupervisorMsg, ModeAndLawUnsetAreTheServicesAndUnknownValuesAreRefused) {
  EXPECT_FALSE(ModeFromMsg(msg::SUP_MODE_UNSET).has_value());
  EXPECT_EQ(ModeFromMsg(msg::SUP_MODE_STEP), Mode::kStep);
  EXPECT_EQ(ModeFromMsg(msg::SUP_MODE_CONTINUOUS), Mode::kContinuous);
  EXPECT_THROW(ModeFromMsg(static_cast<msg::SupervisorMode>(5)), InputError);
  EXPECT_FALSE(LawFromMsg(msg::SUP_LAW_UNSET).has_value());
  EXPECT_EQ(LawFromMsg(msg::SUP_LAW_HYBRID), Law::kHybrid);
  EXPECT_EQ(LawFromMsg(msg::SUP_LAW_POSE), Law::kPose);
  EXPECT_THROW(LawFromMsg(static_cast<msg::SupervisorLaw>(9)), InputError);
  for (Mode m : {Mode::kStep, Mode::kContinuous}) EXPECT_EQ(ModeFromMsg(ToMsg(m)), m);
  for (Law l : {Law::kHybrid, Law::kPose}) EXPECT_EQ(LawFromMsg(ToMsg(l)), l);
}

TEST(SupervisorMsg, AcquiredCarriesEachServicesComputeAndTheFrameStamp) {
  AcquiredMsg m;
  m.frame.width(4);
  m.frame.height(2);
  m.frame.pixels(std::vector<uint8_t>(8, 7));
  m.frame.header().seq(42);
  m.servo.status(msg::REPLY_OK);
  m.servo.error_mean_abs(3.5);
  m.servo.compute_ms(1.25);
  m.servo.phase(msg::SERVO_PHASE_COARSE);
  m.dfd.status(msg::REPLY_OK);
  m.dfd.gradient_g(9);
  m.dfd.compute_ms(2.5);
  m.frame_stamp_s = 100.5;
  m.frame_receipt_ms = 0.75;
  m.frame.step(4);
  m.frame.encoding("mono8");
  const Result<Acquired> r = ToAcquired(m, /*with_servo=*/true, /*with_tracker=*/false);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const Acquired& a = *r;
  EXPECT_EQ(a.frame_seq, 42u);
  EXPECT_EQ(a.servo.error_mean_abs, 3.5);
  EXPECT_EQ(a.servo.compute_ms, 1.25);
  EXPECT_EQ(a.servo.phase, ServoPhase::kCoarse);
  EXPECT_EQ(a.dfd_compute_ms, 2.5);
  EXPECT_EQ(a.frame_stamp_s, 100.5);
  EXPECT_EQ(a.frame_receipt_ms, 0.75);
  EXPECT_TRUE(a.g_ok);
}

// A frame whose header disagrees with its pixels is refused, not read past
// the buffer's end (fuzz target msg_converters); mono16 becomes 8-bit grey.
TEST(SupervisorMsg, AcquiredRefusesAFrameShorterThanItsHeaderAndScalesMono16) {
  AcquiredMsg m;
  m.frame.width(64);
  m.frame.height(64);
  m.frame.step(64);
  m.frame.encoding("mono8");
  m.frame.pixels(std::vector<uint8_t>(10, 1));
  const Result<Acquired> short_frame = ToAcquired(m, true, false);
  ASSERT_FALSE(short_frame.ok());
  EXPECT_NE(short_frame.status().message().find("pixel buffer"), std::string::npos) << short_frame.status().message();
  m.frame.pixels({});
  EXPECT_FALSE(ToAcquired(m, true, false).ok());
  m.frame.width(2);
  m.frame.height(1);
  m.frame.step(4);
  m.frame.encoding("mono16");
  m.frame.pixels({0x00, 0x80, 0xff, 0xff});  // little endian: 32768, 65535
  const Result<Acquired> deep = ToAcquired(m, true, false);
  ASSERT_TRUE(deep.ok()) << deep.status().ToString();
  ASSERT_EQ(deep->image.type(), CV_8UC1);
  EXPECT_EQ(deep->image.at<uint8_t>(0, 0), 128);
  EXPECT_EQ(deep->image.at<uint8_t>(0, 1), 255);
}

TEST(SupervisorMsg, StatusCarriesTheRecordsTimings) {
  IterationRecord rec;
  rec.error_mean_abs = 4;
  rec.servo_compute_ms = 1;
  rec.dfd_compute_ms = 2;
  rec.supervisor_ms = 0.1;
  rec.frame_receipt_ms = 0.5;
  rec.frame_to_command_ms = 6.5;
  const msg::SupervisorStatus s = StatusMsg("depth", 3, rec, "", 7);
  EXPECT_EQ(s.iteration(), 3u);
  EXPECT_EQ(s.header().seq(), 7u);
  EXPECT_EQ(s.error_mean_abs(), 4);
  EXPECT_EQ(s.servo_compute_ms(), 1);
  EXPECT_EQ(s.dfd_compute_ms(), 2);
  EXPECT_EQ(s.frame_receipt_ms(), 0.5);
  EXPECT_EQ(s.frame_to_command_ms(), 6.5);
  EXPECT_LT(StatusMsg("teach", 0, {}, "x", 8).frame_to_command_ms(), 0) << "no command outside iterations";
}

}  // namespace
}  // namespace semvs::supervisor
