#include "semvs/dfd/sharpness.h"

#include <cmath>

#include <gtest/gtest.h>

#include "test_images.h"

namespace semvs::dfd {
namespace {

// The 4×3 image every hand computation below uses:
//   1 3 6 10
//   2 2 5  5
//   0 4 4  8
cv::Mat Tiny() {
  return (cv::Mat_<uint8_t>(3, 4) << 1, 3, 6, 10, 2, 2, 5, 5, 0, 4, 4, 8);
}

double Value(SharpnessFunction f, const SharpnessOptions& o = {}) {
  auto v = Sharpness(Tiny(), {}, f, o);
  EXPECT_TRUE(v.ok()) << v.status().ToString();
  return v.ok() ? v->value : NAN;
}

TEST(Sharpness, ThresholdAbsoluteGradientByHand) {
  // |2|+|3|+|4| + 0+3+0 + 4+0+4 = 20.
  EXPECT_DOUBLE_EQ(Value(SharpnessFunction::kThresholdAbsoluteGradient), 20.0);
  SharpnessOptions o;
  o.threshold = 4;  // terms ≥ 4 are dropped: 2+3 + 3 = 8
  EXPECT_DOUBLE_EQ(Value(SharpnessFunction::kThresholdAbsoluteGradient, o), 8.0);
}

TEST(Sharpness, SquaredGradientByHand) {
  EXPECT_DOUBLE_EQ(Value(SharpnessFunction::kSquaredGradient), 70.0);
  SharpnessOptions o;
  o.threshold = 10;  // drops 16, 16, 16: 4+9 + 9 = 22
  EXPECT_DOUBLE_EQ(Value(SharpnessFunction::kSquaredGradient, o), 22.0);
}

TEST(Sharpness, BrennerByHand) {
  // (6−1)²+(10−3)² + 3²+3² + 4²+4² = 124.
  EXPECT_DOUBLE_EQ(Value(SharpnessFunction::kBrenner), 124.0);
}

TEST(Sharpness, TenengradByHandOnInteriorPixels) {
  // (1,1): gx = 5+6+4 = 15, gy = 13−12 = 1; (1,2): gx = 7+6+4 = 17, gy = 25−20 = 5.
  EXPECT_DOUBLE_EQ(Value(SharpnessFunction::kTenengrad), 225 + 1 + 289 + 25);
}

TEST(Sharpness, NormalizedVarianceByHand) {
  // μ = 50/12, Σ(I−μ)² = 300 − 2500/12 = 275/3; /(MNμ) = (275/3)/50.
  EXPECT_NEAR(Value(SharpnessFunction::kNormalizedVariance), 275.0 / 150.0, 1e-9);
}

TEST(Sharpness, VollathF4AndF5ByHand) {
  EXPECT_DOUBLE_EQ(Value(SharpnessFunction::kVollathF4), 168.0 - 88.0);
  // 168 − 9·(50/12)² = 11.75.
  EXPECT_NEAR(Value(SharpnessFunction::kVollathF5), 11.75, 1e-9);
}

TEST(Sharpness, RangeAndEntropyByHand) {
  EXPECT_DOUBLE_EQ(Value(SharpnessFunction::kRange), 10.0);
  // Six levels once, three levels twice: H = ½log2(12) + ½log2(6).
  EXPECT_NEAR(Value(SharpnessFunction::kEntropy), 0.5 * std::log2(12.0) + 0.5 * std::log2(6.0), 1e-12);
}

TEST(Sharpness, GaussianDerivativeIsExactOnARamp) {
  cv::Mat ramp(20, 20, CV_32F);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x) ramp.at<float>(y, x) = 2.f * x + 3.f * y;
  SharpnessOptions o;
  o.gaussian_derivative_sigma_px = 1.0;  // radius 3 → 14×14 inner pixels
  auto v = Sharpness(ramp, {}, SharpnessFunction::kGaussianDerivative, o);
  ASSERT_TRUE(v.ok());
  EXPECT_NEAR(v->value, 196.0 * (4 + 9), 1e-2);
  // Tenengrad on the same ramp: (4·4)² + (6·4)² per interior pixel.
  auto t = Sharpness(ramp, {}, SharpnessFunction::kTenengrad);
  EXPECT_NEAR(t->value, 18 * 18 * (256.0 + 576.0), 1e-6);
}

TEST(Sharpness, ConstantImageGivesZeroForDerivativeAndCorrelationFunctions) {
  cv::Mat flat(16, 16, CV_8U, cv::Scalar(90));
  for (SharpnessFunction f : {SharpnessFunction::kThresholdAbsoluteGradient, SharpnessFunction::kBrenner,
                              SharpnessFunction::kTenengrad, SharpnessFunction::kNormalizedVariance,
                              SharpnessFunction::kVollathF5,
                              SharpnessFunction::kRange, SharpnessFunction::kEntropy}) {
    auto v = Sharpness(flat, {}, f);
    ASSERT_TRUE(v.ok()) << ToString(f);
    EXPECT_NEAR(v->value, 0.0, 1e-6) << ToString(f);
  }
  // F4 (eq. 4.10) has one more product per row in its first sum: rows·c².
  EXPECT_DOUBLE_EQ(Sharpness(flat, {}, SharpnessFunction::kVollathF4)->value, 16 * 90.0 * 90.0);
}

TEST(Sharpness, RoiRestrictsTheSum) {
  cv::Mat img(10, 10, CV_8U, cv::Scalar(0));
  img(cv::Rect(5, 0, 5, 10)).setTo(100);  // a vertical edge between x=4 and x=5
  auto left = Sharpness(img, cv::Rect(0, 0, 5, 10), SharpnessFunction::kSquaredGradient);
  auto across = Sharpness(img, cv::Rect(2, 0, 6, 10), SharpnessFunction::kSquaredGradient);
  ASSERT_TRUE(left.ok() && across.ok());
  EXPECT_EQ(left->value, 0.0);
  EXPECT_DOUBLE_EQ(across->value, 10 * 100.0 * 100.0);
  EXPECT_DOUBLE_EQ(across->value_per_pixel, across->value / 60.0);
}

TEST(Sharpness, SharperImageScoresHigherForGradientFunctions) {
  const cv::Mat tex = testing::Texture(128, 3);
  const cv::Mat blurred = testing::Blur(tex, 2.0);
  for (SharpnessFunction f : AllSharpnessFunctions()) {
    if (f == SharpnessFunction::kEntropy || f == SharpnessFunction::kRange) continue;
    auto a = Sharpness(tex, {}, f);
    auto b = Sharpness(blurred, {}, f);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_GT(a->value, b->value) << ToString(f);
  }
}

TEST(Sharpness, BadInputIsRefusedWithAReason) {
  EXPECT_EQ(Sharpness(cv::Mat(), {}, SharpnessFunction::kBrenner).status().code(), StatusCode::kInvalidInput);
  cv::Mat color(8, 8, CV_8UC3, cv::Scalar::all(1));
  EXPECT_EQ(Sharpness(color, {}, SharpnessFunction::kBrenner).status().code(), StatusCode::kInvalidInput);
  auto outside = Sharpness(Tiny(), cv::Rect(2, 1, 5, 5), SharpnessFunction::kBrenner);
  EXPECT_EQ(outside.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(outside.status().message().find("not inside"), std::string::npos);
  SharpnessOptions bad;
  bad.threshold = -1;
  EXPECT_EQ(Sharpness(Tiny(), {}, SharpnessFunction::kBrenner, bad).status().code(), StatusCode::kInvalidInput);
  cv::Mat zero(8, 8, CV_8U, cv::Scalar(0));
  EXPECT_EQ(Sharpness(zero, {}, SharpnessFunction::kNormalizedVariance).status().code(), StatusCode::kRefused);
}

TEST(Sharpness, NamesRoundTrip) {
  for (SharpnessFunction f : AllSharpnessFunctions()) {
    auto p = ParseSharpnessFunction(ToString(f));
    ASSERT_TRUE(p.ok());
    EXPECT_EQ(*p, f);
  }
  auto bad = ParseSharpnessFunction("laplace");
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("brenner"), std::string::npos);
}

TEST(PreFilter, MedianRemovesAnImpulse) {
  cv::Mat img(9, 9, CV_8U, cv::Scalar(50));
  img.at<uint8_t>(4, 4) = 250;
  PreFilterOptions o;
  o.filter = PreFilter::kMedian3;
  auto f = PrefilterRoi(img, {}, o);
  ASSERT_TRUE(f.ok());
  EXPECT_FLOAT_EQ(f->at<float>(4, 4), 50.f);
}

TEST(PreFilter, GaussianAndNonLocalMeansReduceNoise) {
  const cv::Mat noisy = testing::To8U(testing::AddNoise(testing::Blur(testing::Texture(96, 5), 2.0), 8.0, 9));
  auto raw = EstimateNoiseLevel(noisy);
  ASSERT_TRUE(raw.ok());
  for (PreFilter pf : {PreFilter::kGaussian, PreFilter::kNonLocalMeans, PreFilter::kMedian3}) {
    PreFilterOptions o;
    o.filter = pf;
    auto f = PrefilterRoi(noisy, {}, o);
    ASSERT_TRUE(f.ok()) << ToString(pf);
    auto after = EstimateNoiseLevel(*f);
    ASSERT_TRUE(after.ok());
    EXPECT_LT(*after, 0.7 * *raw) << ToString(pf);
  }
}

TEST(NoiseLevel, RecoversWhiteNoiseOnAFlatImage) {
  cv::Mat flat(192, 192, CV_32F, cv::Scalar(100));
  auto s = EstimateNoiseLevel(testing::AddNoise(flat, 5.0, 11));
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(*s, 5.0, 0.5);
}

TEST(NoiseLevel, RecoversWhiteNoiseOnATexturedImage) {
  const cv::Mat smooth = testing::Blur(testing::Texture(192, 2), 3.0);
  auto s = EstimateNoiseLevel(testing::AddNoise(smooth, 4.0, 12));
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(*s, 4.0, 0.6);
  auto clean = EstimateNoiseLevel(smooth);
  EXPECT_LT(*clean, 0.5);
}

}  // namespace
}  // namespace semvs::dfd
