// Real data (issue 22): the noise estimator on real textures, the real-texture
// sample registered against its source image, and the scenario loader's
// error for a missing file. The images come from Debian packages listed in
// deploy/packages.txt (opencv-doc, visp-images-data): a missing one fails here
// with the file and package named.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <cmath>

#include "real_bench.h"
#include "semvs/common/check.h"
#include "semvs/common/noise_level.h"
#include "semvs/dfd/gradient.h"
#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"

namespace semvs::bench_real {
namespace {

const std::string kFruits = OpencvDataDir() + "/fruits.jpg";
const std::string kBaboon = OpencvDataDir() + "/baboon.jpg";
const std::string kKlimt = VispImagesDir() + "/Klimt/Klimt.png";
const std::string kSolvay = VispImagesDir() + "/Solvay/Solvay_conference_1927_Version2_640x440.png";
const std::string kAero3 = OpencvDataDir() + "/aero3.jpg";

TEST(RealNoise, WithinTwentyPercentOnARealTextureAtFocusAndBlurred) {
  const BlurStack st = MakeBlurStack(LoadGrey(kFruits), {0.0, 2.0, 4.0}, 2.0, 11);
  for (size_t i = 0; i < st.frames.size(); ++i) {
    auto e = EstimateNoiseLevelRobust(st.frames[i]);
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    EXPECT_NEAR(e->sigma / st.noise_truth, 1.0, 0.2) << "sigma_blur " << st.sigma_px[i];
  }
}

TEST(RealNoise, WithinTwentyPercentOnFilmGrainAndAerialTextureAtFocus) {
  // Solvay (a scanned 1927 photograph: film grain) and aero3 (aerial view):
  // the sharpest frames are the hardest (16-px blocks read +21 % and +13 %).
  for (const std::string& file : {kSolvay, kAero3}) {
    const BlurStack st = MakeBlurStack(LoadGrey(file), {0.0, 0.5, 1.0, 3.0}, 2.0, 15);
    for (size_t i = 0; i < st.frames.size(); ++i) {
      auto e = EstimateNoiseLevelRobust(st.frames[i]);
      ASSERT_TRUE(e.ok()) << e.status().ToString();
      EXPECT_NEAR(e->sigma / st.noise_truth, 1.0, 0.2) << file << " sigma_blur " << st.sigma_px[i];
    }
  }
}

TEST(RealNoise, SharpKlimtCarriesItsOwnPixelScaleNoise) {
  // The known miss (docs/dfd.md): the source file itself, without any added
  // noise and not rounded, reads several grey levels of white-like content,
  // and the sharp frame of the stack reads what that plus the added noise
  // make in quadrature: the estimator sees the file's own noise, not texture.
  cv::Mat source;
  LoadGrey(kKlimt).convertTo(source, CV_32F, 215.0 / 255.0, 20.0);
  auto own = EstimateNoiseLevelRobust(source);
  ASSERT_TRUE(own.ok());
  const BlurStack st = MakeBlurStack(LoadGrey(kKlimt), {0.0, 1.0}, 2.0, 16);
  EXPECT_GT(own->sigma, 2.0 * st.noise_truth);
  auto sharp = EstimateNoiseLevelRobust(st.frames[0]);
  ASSERT_TRUE(sharp.ok());
  const double quadrature = std::hypot(own->sigma, st.noise_truth);
  EXPECT_NEAR(sharp->sigma / quadrature, 1.0, 0.15);
  // One pixel of blur removes the file's pixel-scale content: the added noise alone.
  auto blurred = EstimateNoiseLevelRobust(st.frames[1]);
  ASSERT_TRUE(blurred.ok());
  EXPECT_NEAR(blurred->sigma / st.noise_truth, 1.0, 0.05);
}

TEST(RealNoise, BlurredFineTextureIsNotTakenForNoise) {
  // Baboon fur: the whole-image Immerkær estimate is ~4x high at focus; the
  // robust one is within 5 % once the texture is blurred (σ ≥ 1 px).
  const BlurStack st = MakeBlurStack(LoadGrey(kBaboon), {1.0, 3.0, 5.0}, 2.0, 12);
  for (size_t i = 0; i < st.frames.size(); ++i) {
    auto e = EstimateNoiseLevelRobust(st.frames[i]);
    ASSERT_TRUE(e.ok());
    EXPECT_NEAR(e->sigma / st.noise_truth, 1.0, 0.05) << "sigma_blur " << st.sigma_px[i];
  }
}

TEST(RealNoise, SharpFineTextureStaysBelowTheOldEstimate) {
  // The known limit (docs/dfd.md): at focus, fine texture everywhere still
  // reads high, but far less than the whole-image mean did (8.6 here).
  const BlurStack st = MakeBlurStack(LoadGrey(kBaboon), {0.0}, 2.0, 13);
  auto e = EstimateNoiseLevelRobust(st.frames[0]);
  ASSERT_TRUE(e.ok());
  EXPECT_LT(e->sigma, 2.0 * st.noise_truth);
  EXPECT_GT(e->sigma, 0.9 * st.noise_truth);
}

TEST(RealNoise, GradientFeatureReportsTheRobustLevel) {
  const BlurStack st = MakeBlurStack(LoadGrey(kFruits), {0.0}, 2.0, 14);
  dfd::GradientOptions go;
  auto g = dfd::ComputeGradientFeature(st.frames[0], {}, go);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_NEAR(g->noise_level / st.noise_truth, 1.0, 0.2);
}

TEST(RealNoise, BadInputIsRefused) {
  EXPECT_FALSE(EstimateNoiseLevelRobust(cv::Mat()).ok());
  EXPECT_FALSE(EstimateNoiseLevelRobust(cv::Mat(64, 64, CV_8UC3, cv::Scalar::all(9))).ok());
  EXPECT_FALSE(EstimateNoiseLevelRobust(cv::Mat(5, 5, CV_8U, cv::Scalar(9))).ok());
  // All saturated: no block carries noise.
  EXPECT_FALSE(EstimateNoiseLevelRobust(cv::Mat(128, 128, CV_8U, cv::Scalar(255))).ok());
  RobustNoiseOptions bad;
  bad.quantile = 0.9;
  EXPECT_FALSE(EstimateNoiseLevelRobust(cv::Mat(128, 128, CV_8U, cv::Scalar(9)), bad).ok());
}

// The image the sample should show at `pose` under the parallel projection of
// sim.h (X_c = x_F, Y_c = −y_F; u = u0 + p X_c, v = v0 + p Y_c): each pixel's
// plate point, mapped to the file's pixel (file row 0 at +y, column 0 at −x).
cv::Mat ExpectedView(const cv::Mat& file, double width_um, const Pose6& pose, const sim::ColumnState& col, double p) {
  const double texel = width_um / file.cols;
  const double height_um = width_um * file.rows / file.cols;
  const Eigen::Matrix3d R = pose.ToIsometry().linear();
  cv::Mat mx(col.height, col.width, CV_32F), my(col.height, col.width, CV_32F);
  const double u0 = 0.5 * (col.width - 1), v0 = 0.5 * (col.height - 1);
  for (int v = 0; v < col.height; ++v) {
    for (int u = 0; u < col.width; ++u) {
      const Eigen::Vector3d f((u - u0) / p, -(v - v0) / p, 0.0);
      const Eigen::Vector3d o = R.transpose() * (f - Eigen::Vector3d(pose.x_um, pose.y_um, pose.z_um));
      mx.at<float>(v, u) = static_cast<float>((o.x() + 0.5 * width_um) / texel - 0.5);
      my.at<float>(v, u) = static_cast<float>((0.5 * height_um - o.y()) / texel - 0.5);
    }
  }
  cv::Mat f32, out;
  file.convertTo(f32, CV_32F);
  cv::remap(f32, out, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(51));
  return out;
}

// Residual affine map between the rendered image and the expected view (ECC).
cv::Mat Residual(const cv::Mat& expected, const cv::Mat& rendered) {
  cv::Mat r32;
  rendered.convertTo(r32, CV_32F);
  cv::Mat W = cv::Mat::eye(2, 3, CV_32F);
  cv::findTransformECC(expected, r32, W, cv::MOTION_AFFINE,
                       cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-6), cv::noArray(), 3);
  return W;
}

class RealSampleRegistration : public ::testing::TestWithParam<Pose6> {};

TEST_P(RealSampleRegistration, RendersTheSourceImageAtItsScaleAndPose) {
  const double width_um = 250;
  const auto sample = sim::MakeFromImageFile(kKlimt, width_um);
  sim::Scenario sc = sim::LoadScenario("real-klimt-1000x");
  ASSERT_DOUBLE_EQ(sc.sample->size_x_um(), width_um);
  sc.sample = sample;
  const sim::Microscope mic(sc);
  sim::ColumnState col = sc.column;
  col.working_distance_mm = mic.InFocusWorkingDistanceMm(GetParam());
  const sim::SimImage img = mic.RenderNoiseFree(GetParam(), col);
  const cv::Mat expected = ExpectedView(LoadGrey(kKlimt), width_um, GetParam(), col, mic.PixelsPerUm(col));
  const cv::Mat W = Residual(expected, img.frame.image);
  // Identity within 0.3 % in the linear part and 0.3 px in translation.
  EXPECT_NEAR(W.at<float>(0, 0), 1.0, 3e-3);
  EXPECT_NEAR(W.at<float>(1, 1), 1.0, 3e-3);
  EXPECT_NEAR(W.at<float>(0, 1), 0.0, 3e-3);
  EXPECT_NEAR(W.at<float>(1, 0), 0.0, 3e-3);
  EXPECT_NEAR(W.at<float>(0, 2), 0.0, 0.3);
  EXPECT_NEAR(W.at<float>(1, 2), 0.0, 0.3);
  // And the check can fail: the upside-down file does not register.
  cv::Mat flipped;
  cv::flip(expected, flipped, 0);
  cv::Mat r32, zncc;
  img.frame.image.convertTo(r32, CV_32F);
  cv::matchTemplate(r32, expected, zncc, cv::TM_CCOEFF_NORMED);
  const double good = zncc.at<float>(0, 0);
  cv::matchTemplate(r32, flipped, zncc, cv::TM_CCOEFF_NORMED);
  EXPECT_GT(good, 0.9);
  EXPECT_LT(zncc.at<float>(0, 0), 0.5);
}

INSTANTIATE_TEST_SUITE_P(Poses, RealSampleRegistration,
                         ::testing::Values(Pose6{}, Pose6{12.0, -7.0, 0, 0, 0, 4.0 * kDegToRad}),
                         [](const ::testing::TestParamInfo<Pose6>& info) {
                           return info.param.x_um == 0 ? std::string("AtRest") : std::string("MovedAndTurned");
                         });

TEST(RealSampleScenario, MissingImageFileNamesTheFileAndPackage) {
  try {
    sim::MakeSampleFromYaml(YAML::Load("{kind: image, path: /nonexistent/realdata.png, width_um: 100}"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("/nonexistent/realdata.png"), std::string::npos) << m;
    EXPECT_NE(m.find("visp-images-data"), std::string::npos) << m;
  }
  EXPECT_THROW(sim::MakeSampleFromYaml(YAML::Load("{kind: image, path: " + kKlimt +
                                                  ", width_um: 100, height_per_grey_um: 0.1, height_range_um: 5}")),
               InputError);
}

TEST(RealSampleScenario, ShippedRealScenariosLoad) {
  for (const char* name : {"real-klimt-1000x", "real-klimt-relief-1000x", "real-baboon-1000x"}) {
    const sim::Scenario sc = sim::LoadScenario(name);
    EXPECT_EQ(sc.sample->kind(), "image") << name;
  }
  EXPECT_FALSE(sim::LoadScenario("real-klimt-relief-1000x").sample->flat());
}

}  // namespace
}  // namespace semvs::bench_real
