#include "semvs/dfd/fourier_blur.h"

#include <cmath>

#include <gtest/gtest.h>

#include "test_images.h"

namespace semvs::dfd {
namespace {

TEST(FourierBlur, RecoversAKnownGaussianBlur) {
  const cv::Mat ref = testing::Blur(testing::Texture(256, 21), 0.8);
  auto r = FourierReference::Create(ref, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  for (double s : {1.0, 2.0, 3.0}) {
    auto e = EstimateBlur(*r, testing::Blur(ref, s));
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    EXPECT_NEAR(e->sigma_px, s, 0.08 * s) << "true sigma " << s;
    EXPECT_GT(e->bins_used, 100);
  }
}

TEST(FourierBlur, SameImageGivesZeroAndSharperGivesNegativeSigmaSq) {
  const cv::Mat sharp = testing::Blur(testing::Texture(128, 22), 0.8);
  const cv::Mat ref = testing::Blur(sharp, 2.0);
  auto r = FourierReference::Create(ref, {});
  ASSERT_TRUE(r.ok());
  auto same = EstimateBlur(*r, ref);
  ASSERT_TRUE(same.ok());
  EXPECT_NEAR(same->sigma_sq_px2, 0.0, 1e-6);
  auto sharper = EstimateBlur(*r, sharp);
  ASSERT_TRUE(sharper.ok());
  EXPECT_LT(sharper->sigma_sq_px2, -2.0);
  EXPECT_EQ(sharper->sigma_px, 0.0);
}

TEST(FourierBlur, NoisyImagesWithNoiseModelAndBiasCorrection) {
  const cv::Mat clean_ref = testing::Blur(testing::Texture(256, 23), 0.8);
  FourierBlurOptions o;
  o.noise_level = 4.0;  // known here; the service estimates it per frame
  auto r = FourierReference::Create(testing::AddNoise(clean_ref, 4.0, 100), {}, o);
  ASSERT_TRUE(r.ok());
  // §4.3.3: the bias from images at the reference depth.
  std::vector<cv::Mat> same;
  for (uint64_t s = 101; s < 105; ++s) same.push_back(testing::AddNoise(clean_ref, 4.0, s));
  auto bias = CalibrateNoiseBias(*r, same);
  ASSERT_TRUE(bias.ok());
  EXPECT_LT(std::abs(*bias), 0.6);
  for (double s : {1.5, 2.5}) {
    auto e = EstimateBlurWithBias(*r, testing::AddNoise(testing::Blur(clean_ref, s), 4.0, 200), *bias);
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    EXPECT_NEAR(e->sigma_px, s, 0.15 * s) << "true sigma " << s;
    EXPECT_GT(e->sigma_sq_std_px2, 0.0);
  }
}

TEST(FourierBlur, TextureLessReferenceIsRefused) {
  cv::Mat flat(64, 64, CV_8U, cv::Scalar(80));
  auto r = FourierReference::Create(flat, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
  EXPECT_EQ(r.status().message().rfind("no focus information", 0), 0u);
}

TEST(FourierBlur, BadInput) {
  const cv::Mat ref = testing::Texture(64, 1);
  EXPECT_EQ(FourierReference::Create(ref, cv::Rect(0, 0, 8, 8)).status().code(), StatusCode::kInvalidInput);
  FourierBlurOptions o;
  o.max_radius_cpp = 0.7;
  EXPECT_EQ(FourierReference::Create(ref, {}, o).status().code(), StatusCode::kInvalidInput);
  auto r = FourierReference::Create(ref, cv::Rect(0, 0, 64, 64));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(EstimateBlur(*r, cv::Mat(32, 32, CV_32F)).status().code(), StatusCode::kInvalidInput);
  EXPECT_EQ(CalibrateNoiseBias(*r, {ref}).status().code(), StatusCode::kInvalidInput);
}

}  // namespace
}  // namespace semvs::dfd
