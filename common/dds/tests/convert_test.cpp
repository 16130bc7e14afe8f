#include <gtest/gtest.h>

#include "semvs/dds/convert.h"

namespace semvs::dds {
namespace {

Frame MakeFrame(int w, int h) {
  Frame f;
  f.image.create(h, w, CV_8UC1);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) f.image.at<uint8_t>(r, c) = static_cast<uint8_t>((r * 31 + c * 7) & 0xff);
  f.seq = 42;
  f.stamp_s = 1234.5;
  f.pixel_size_um = 0.223;
  f.magnification = 1000;
  f.working_distance_mm = 10;
  f.dwell_time_us = 1;
  f.stage_pose = Pose6{1, 2, 3, 0.1, 0.2, 0.3};
  return f;
}

TEST(Convert, FrameRoundTripKeepsEveryByteAndField) {
  const Frame f = MakeFrame(64, 48);
  const msg::Frame m = ToMsg(f);
  EXPECT_EQ(m.pixels().size(), 64u * 48u);
  EXPECT_EQ(m.encoding(), "mono8");
  const Result<Frame> back = FromMsg(m);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(cv::norm(back->image, f.image, cv::NORM_INF), 0);
  EXPECT_EQ(back->seq, 42u);
  EXPECT_NEAR(back->stamp_s, 1234.5, 1e-6);
  ASSERT_TRUE(back->stage_pose.has_value());
  EXPECT_DOUBLE_EQ(back->stage_pose->rz_rad, 0.3);
}

TEST(Convert, BufferDisagreeingWithHeaderIsRefused) {
  msg::Frame m = ToMsg(MakeFrame(64, 48));
  m.pixels().pop_back();
  const auto r = FromMsg(m);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(r.status().message().find("expected step x height"), std::string::npos);
}

TEST(Convert, BadHeaderFieldsAreRefused) {
  msg::Frame m = ToMsg(MakeFrame(8, 8));
  m.encoding("rgb8");
  EXPECT_FALSE(FromMsg(m).ok());
  m = ToMsg(MakeFrame(8, 8));
  m.step(4);
  EXPECT_FALSE(FromMsg(m).ok());
  m = ToMsg(MakeFrame(8, 8));
  m.width(0);
  EXPECT_FALSE(FromMsg(m).ok());
}

TEST(Convert, RosImageMirrorHasSameLayout) {
  const msg::Frame m = ToMsg(MakeFrame(16, 4));
  const auto img = ToRosImage(m);
  EXPECT_EQ(img.width(), 16u);
  EXPECT_EQ(img.height(), 4u);
  EXPECT_EQ(img.step(), 16u);
  EXPECT_EQ(img.data(), m.pixels());
}

}  // namespace
}  // namespace semvs::dds

namespace semvs::dds {
namespace {

// A bool byte that is neither 0 nor 1 (fastcdr throws BadParamException) is
// refused by deserialize() — it used to escape DataReader::take (fuzz target
// msg_converters); a well-formed sample still round-trips.
TEST(TypeSupport, MalformedSampleIsRefusedNotThrown) {
  msg::CalibrationRequest m;
  m.model("parallel");
  m.views(5);
  m.hand_eye(true);  // the last field: the payload's last non-padding byte is 1
  TypeSupportOf<msg::CalibrationRequest>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&m)());
  ASSERT_TRUE(type.serialize(&m, &payload));
  msg::CalibrationRequest back;
  ASSERT_TRUE(type.deserialize(&payload, &back));
  EXPECT_TRUE(back.hand_eye());
  EXPECT_EQ(back.views(), 5u);
  uint32_t last = payload.length - 1;
  while (last > 0 && payload.data[last] == 0) --last;
  ASSERT_EQ(payload.data[last], 1);
  payload.data[last] = 7;
  bool ok = true;
  EXPECT_NO_THROW(ok = type.deserialize(&payload, &back));
  EXPECT_FALSE(ok);
}

}  // namespace
}  // namespace semvs::dds
