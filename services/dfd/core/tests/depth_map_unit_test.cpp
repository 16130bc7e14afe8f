// Shape from focus (depth_map.h) on synthetic sweeps: the local measure is the
// sharpness function on a window, a known peak is recovered, bad input refused.
#include <cmath>

#include <gtest/gtest.h>

#include "semvs/dfd/depth_map.h"
#include "test_images.h"

namespace semvs::dfd {
namespace {

using testing::AddNoise;
using testing::Blur;
using testing::Texture;
using testing::To8U;

DepthMapOptions Options(int window_px, int fit_half_width_frames = 10) {
  DepthMapOptions o;
  o.window_px = window_px;
  o.fit_half_width_frames = fit_half_width_frames;
  return o;
}

// A planar sweep: blur σ = 0.1 px/µm · |z − z_focus| on top of the texture.
std::vector<FocusSweepFrame> PlanarSweep(double z_focus_um, uint64_t seed) {
  const cv::Mat tex = Texture(128, seed);
  std::vector<FocusSweepFrame> sweep;
  for (double z = -30; z <= 30 + 1e-9; z += 3)
    sweep.push_back({z, To8U(AddNoise(Blur(tex, 0.1 * std::abs(z - z_focus_um)), 2.0, seed + 7 + int(z + 100)))});
  return sweep;
}

TEST(DepthMapUnit, LocalMeasureIsTheSharpnessFunctionOnTheWindow) {
  const cv::Mat img = To8U(Texture(96, 3));
  DepthMapOptions o;
  o.window_px = 15;
  for (SharpnessFunction f : {SharpnessFunction::kTenengrad, SharpnessFunction::kSquaredGradient,
                              SharpnessFunction::kBrenner}) {
    o.function = f;
    auto local = LocalFocusMeasure(img, o);
    ASSERT_TRUE(local.ok()) << local.status().ToString();
    // The window at (48, 48), with the neighbour terms of its border: for
    // Sobel the ROI one pixel wider, for the horizontal differences the ROI
    // wider to the right by the difference's reach.
    const int reach = f == SharpnessFunction::kBrenner ? 2 : 1;
    const cv::Rect roi = f == SharpnessFunction::kTenengrad ? cv::Rect(40, 40, 17, 17) : cv::Rect(41, 41, 15 + reach, 15);
    auto whole = Sharpness(img, roi, f);
    ASSERT_TRUE(whole.ok());
    EXPECT_NEAR(local->at<float>(48, 48) * 15 * 15, whole->value, 1e-4 * whole->value) << ToString(f);
  }
}

TEST(DepthMapUnit, RecoversAnOffGridFocus) {
  auto map = EstimateDepthMap(PlanarSweep(4.4, 11), Options(31, 4));
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_NEAR(map->best_focus_z_um, 4.4, 0.5);
  EXPECT_GT(map->coverage, 0.95);
  cv::Scalar mean, sd;
  cv::meanStdDev(map->peak_z_um, mean, sd, map->mask);
  EXPECT_NEAR(mean[0], 4.4, 0.5);
  EXPECT_LT(sd[0], 1.0);
  double lo = 0, hi = 0;
  cv::minMaxLoc(map->confidence, &lo, &hi, nullptr, nullptr, map->mask);
  EXPECT_GT(lo, 0.0);
  EXPECT_LT(hi, 1.0);
}

TEST(DepthMapUnit, RefusesBadSweepsAndOptions) {
  DepthMapOptions o;
  std::string why;
  o.function = SharpnessFunction::kEntropy;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("local"), std::string::npos) << why;
  o = {};
  o.window_px = 40;
  EXPECT_FALSE(o.IsValid(&why));
  auto sweep = PlanarSweep(0, 2);
  std::swap(sweep[3], sweep[4]);  // z no longer increasing
  auto unordered = EstimateDepthMap(sweep, {});
  ASSERT_FALSE(unordered.ok());
  EXPECT_EQ(unordered.status().code(), StatusCode::kInvalidInput);
  sweep = PlanarSweep(0, 2);
  sweep[5].image = cv::Mat(64, 64, CV_8U, cv::Scalar(1));
  EXPECT_EQ(EstimateDepthMap(sweep, {}).status().code(), StatusCode::kInvalidInput);
  sweep = PlanarSweep(0, 2);
  sweep.resize(3);
  EXPECT_EQ(EstimateDepthMap(sweep, {}).status().code(), StatusCode::kInvalidInput);
  // The focus beyond the sweep's end: no bracketed peak.
  auto outside = EstimateDepthMap(PlanarSweep(60, 2), Options(31));
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(outside.status().code(), StatusCode::kRefused);
}

TEST(DepthMapUnit, UniformFramesHaveNoFocusInformation) {
  std::vector<FocusSweepFrame> sweep;
  for (int i = 0; i < 15; ++i)
    sweep.push_back({i * 2.0, To8U(AddNoise(cv::Mat(96, 96, CV_32F, cv::Scalar(120)), 3.0, 100 + i))});
  auto map = EstimateDepthMap(sweep, Options(21));
  ASSERT_FALSE(map.ok());
  EXPECT_EQ(map.status().code(), StatusCode::kRefused);
  EXPECT_NE(map.status().message().find("no focus information"), std::string::npos) << map.status().message();
}

}  // namespace
}  // namespace semvs::dfd
