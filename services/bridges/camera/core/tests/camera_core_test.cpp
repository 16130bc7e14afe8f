// Unit tests of the camera bridge's core: settings checked against the
// camera's limits (refused, never clipped), frame-id accounting, stamps.
#include <gtest/gtest.h>

#include "semvs/bridges/camera/accounting.h"
#include "semvs/bridges/camera/options.h"

namespace semvs::bridges::camera {
namespace {

CameraLimits FakeLimits() {
  CameraLimits l;
  l.exposure_us = {10, 1e6};
  l.gain_db = {0, 10};
  l.frame_rate_hz = {1, 100};
  l.sensor_width = 2048;
  l.sensor_height = 2048;
  l.width = {1, 2048};
  l.height = {1, 2048};
  l.width_increment = 4;
  l.pixel_formats = {"Mono8", "Mono16", "RGB8Packed"};
  return l;
}

TEST(CameraSettingsCheck, InsideTheRangeIsAccepted) {
  CameraSettings s;
  s.exposure_us = 5000;
  s.gain_db = 3;
  s.frame_rate_hz = 30;
  s.roi = {16, 8, 512, 512};
  EXPECT_TRUE(CheckSettings(s, FakeLimits()).ok());
  s.pixel_format = "Mono16";
  EXPECT_TRUE(CheckSettings(s, FakeLimits()).ok());
}

TEST(CameraSettingsCheck, OutsideTheRangeIsRefusedNamingTheRange) {
  CameraSettings s;
  s.exposure_us = 2e6;
  const Status e = CheckSettings(s, FakeLimits());
  EXPECT_EQ(e.code(), StatusCode::kInvalidInput);
  EXPECT_NE(e.message().find("[10, 1e+06] us"), std::string::npos) << e.message();
  s = {};
  s.gain_db = 11;
  EXPECT_NE(CheckSettings(s, FakeLimits()).message().find("[0, 10] dB"), std::string::npos);
  s = {};
  s.frame_rate_hz = 500;
  EXPECT_NE(CheckSettings(s, FakeLimits()).message().find("[1, 100] Hz"), std::string::npos);
  s = {};
  s.roi = {2000, 0, 100, 100};
  EXPECT_NE(CheckSettings(s, FakeLimits()).message().find("does not fit"), std::string::npos);
  s = {};
  s.roi = {0, 0, 510, 100};
  EXPECT_NE(CheckSettings(s, FakeLimits()).message().find("multiple of the camera's increment 4"), std::string::npos);
  s = {};
  s.pixel_format = "RGB8Packed";
  EXPECT_NE(CheckSettings(s, FakeLimits()).message().find("Mono8 or Mono16"), std::string::npos);
  CameraLimits only8 = FakeLimits();
  only8.pixel_formats = {"Mono8"};
  s = {};
  s.pixel_format = "Mono16";
  EXPECT_NE(CheckSettings(s, only8).message().find("not offered by the camera (it has: Mono8)"), std::string::npos);
}

TEST(CameraBridgeOptions, UnknownKeysAndBadValuesAreRefused) {
  EXPECT_THROW(ReadBridgeOptions(YAML::Load("exposure: 10")), InputError);
  EXPECT_THROW(ReadBridgeOptions(YAML::Load("roi: {w: 10}")), InputError);
  BridgeOptions o = ReadBridgeOptions(YAML::Load("magnification: 0"));
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("magnification"), std::string::npos);
  o = ReadBridgeOptions(YAML::Load("{roi: {x: 1, y: 2, width: 64, height: 32}, magnification: 2, sensor_pixel_um: 5}"));
  EXPECT_TRUE(o.IsValid(&why)) << why;
  EXPECT_EQ(o.settings.roi.width, 64);
  EXPECT_DOUBLE_EQ(o.PixelSizeUm(), 2.5);
}

TEST(FrameIdTracker, CountsGapsAcrossTheSixteenBitWrap) {
  FrameIdTracker t;
  EXPECT_EQ(t.Next(65533), 0u);
  EXPECT_EQ(t.Next(65534), 0u);
  EXPECT_EQ(t.Next(65535), 0u);
  EXPECT_EQ(t.Next(1), 0u) << "0 is skipped on the wrap";
  EXPECT_EQ(t.Next(4), 2u);
  EXPECT_EQ(t.Next(4), 0u) << "a repeat is not a loss";
  EXPECT_EQ(t.lost(), 2u);
  t.Reset();
  EXPECT_EQ(t.Next(100), 0u) << "a new acquisition";
  EXPECT_EQ(t.Next(65535), 0u) << "far back/forward: a camera restart, not 65434 losses";
  EXPECT_EQ(t.Next(2), 1u);
  EXPECT_EQ(t.lost(), 3u);
  FrameIdTracker wide;
  wide.Next(100000);
  EXPECT_EQ(wide.Next(100003), 2u) << "64-bit ids";
}

TEST(StampMapper, KeepsTheCamerasIntervalsOnTheHostEpoch) {
  StampMapper m(1.0);
  const uint64_t host0 = 1'700'000'000'000'000'000ull;
  EXPECT_DOUBLE_EQ(m.ToEpochS(5'000'000'000ull, host0), host0 * 1e-9);
  // 33.3 ms later on the camera, arriving 2 ms late: the camera's interval counts.
  EXPECT_NEAR(m.ToEpochS(5'033'300'000ull, host0 + 35'300'000ull) - host0 * 1e-9, 0.0333, 1e-6);
  EXPECT_EQ(m.resyncs(), 0u);
  // The camera's clock restarted: re-taken from the arrival time.
  EXPECT_NEAR(m.ToEpochS(1'000ull, host0 + 10'000'000'000ull) - host0 * 1e-9, 10.0, 1e-6);
  EXPECT_EQ(m.resyncs(), 1u);
}

}  // namespace
}  // namespace semvs::bridges::camera
