#include "semvs/dfd/depth.h"

#include <cmath>

#include <gtest/gtest.h>

#include "semvs/dfd/fourier_blur.h"
#include "test_images.h"

namespace semvs::dfd {
namespace {

// A synthetic column: σ(Z) = sqrt(0.3² + (0.02 (Z − Z0))²) px, Z0 = 40 µm.
constexpr double kFocus = 40.0;
double SigmaAt(double z) { return std::hypot(0.3, 0.02 * (z - kFocus)); }

class DepthFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    sharp_ = testing::Texture(128, 31, 0.6);
    ref_ = testing::Blur(sharp_, SigmaAt(kFocus));
    auto r = FourierReference::Create(ref_, {});
    ASSERT_TRUE(r.ok());
    fourier_ = *r;
    GradientOptions go;
    go.refuse_textureless = false;
    for (double z = kFocus - 160; z <= kFocus + 30; z += 5) {
      const cv::Mat img = testing::Blur(sharp_, SigmaAt(z));
      TrainingSample t;
      t.z_um = z;
      t.g = ComputeGradientFeature(img, {}, go)->g_per_pixel;
      auto b = EstimateBlur(*fourier_, img);
      t.sigma_valid = b.ok();
      if (b.ok()) t.sigma_px = b->sigma_px;
      samples_.push_back(t);
    }
  }
  double GAt(double z) const {
    GradientOptions go;
    go.refuse_textureless = false;
    return ComputeGradientFeature(testing::Blur(sharp_, SigmaAt(z)), {}, go)->g_per_pixel;
  }
  cv::Mat sharp_, ref_;
  std::optional<FourierReference> fourier_;
  std::vector<TrainingSample> samples_;
};

TEST_F(DepthFixture, BestFocusAndOneSidedRange) {
  auto m = TrainDepthModel(samples_, {});
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_NEAR(m->best_focus_z_um, kFocus, 2.5);
  EXPECT_EQ(m->side, DefocusSide::kBelowFocus);
  EXPECT_NEAR(m->z_min_um, kFocus - 160, 1e-9);
  EXPECT_NEAR(m->z_max_um, m->best_focus_z_um, 1e-9);
  ASSERT_TRUE(m->sigma_model.has_value());
}

TEST_F(DepthFixture, DepthFromGradientAndFromSigma) {
  DepthTrainingOptions o;
  o.sigma_exclusion_um = 20;  // σ is unreliable within ~a depth of field of focus
  auto m = TrainDepthModel(samples_, o);
  ASSERT_TRUE(m.ok());
  for (double z : {kFocus - 137.0, kFocus - 92.0, kFocus - 51.0}) {
    auto dg = DepthFromGradient(*m, GAt(z));
    ASSERT_TRUE(dg.ok());
    EXPECT_FALSE(dg->clamped);
    EXPECT_NEAR(dg->z_um, z, 3.0) << "from G at " << z;
    EXPECT_NEAR(dg->defocus_um, dg->z_um - m->best_focus_z_um, 1e-9);
    auto b = EstimateBlur(*fourier_, testing::Blur(sharp_, SigmaAt(z)));
    ASSERT_TRUE(b.ok());
    auto ds = DepthFromSigma(*m, b->sigma_px);
    ASSERT_TRUE(ds.ok());
    // Eq. 7.26 is an empirical form: on a cone-shaped beam (σ ∝ |Z − Z0|) its
    // error reaches ~10 µm at the far end of a 160 µm range.
    EXPECT_NEAR(ds->z_um, z, 15.0) << "from sigma (7.26) at " << z;
  }
}

TEST_F(DepthFixture, BeamConeSigmaModelIsTighterThanEq726) {
  DepthTrainingOptions o;
  o.sigma_exclusion_um = 20;
  o.sigma_form = SigmaForm::kQuadraticSigmaSq;
  auto m = TrainDepthModel(samples_, o);
  ASSERT_TRUE(m.ok());
  ASSERT_TRUE(m->sigma_sq_quadratic.has_value());
  for (double z : {kFocus - 137.0, kFocus - 92.0, kFocus - 51.0}) {
    auto b = EstimateBlur(*fourier_, testing::Blur(sharp_, SigmaAt(z)));
    ASSERT_TRUE(b.ok());
    auto ds = DepthFromSigma(*m, b->sigma_px);
    ASSERT_TRUE(ds.ok());
    EXPECT_NEAR(ds->z_um, z, 4.0) << "from sigma (beam cone) at " << z;
  }
}

TEST_F(DepthFixture, AboveFocusSideUsesOnlyThoseSamples) {
  DepthTrainingOptions o;
  o.side = DefocusSide::kAboveFocus;
  auto m = TrainDepthModel(samples_, o);  // only 7 samples above focus
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_GE(m->z_min_um, kFocus - 2.5);
  auto d = DepthFromGradient(*m, GAt(kFocus + 20));
  ASSERT_TRUE(d.ok());
  EXPECT_NEAR(d->z_um, kFocus + 20, 4.0);
  o.min_samples = 10;
  EXPECT_EQ(TrainDepthModel(samples_, o).status().code(), StatusCode::kRefused);
}

TEST_F(DepthFixture, ObservationsOutsideTheTrainedRangeAreClamped) {
  auto m = TrainDepthModel(samples_, {});
  ASSERT_TRUE(m.ok());
  auto far = DepthFromGradient(*m, 0.2 * GAt(kFocus - 160));
  ASSERT_TRUE(far.ok());
  EXPECT_TRUE(far->clamped);
  EXPECT_DOUBLE_EQ(far->z_um, m->z_min_um);
  auto sharp = DepthFromGradient(*m, 2.0 * GAt(kFocus));
  ASSERT_TRUE(sharp.ok());
  EXPECT_TRUE(sharp->clamped);
  EXPECT_DOUBLE_EQ(sharp->z_um, m->best_focus_z_um);
}

TEST(Depth, BadInput) {
  EXPECT_EQ(TrainDepthModel({}).status().code(), StatusCode::kInvalidInput);
  std::vector<TrainingSample> s(8);
  for (int i = 0; i < 8; ++i) s[i] = {double(i), 1.0 + i, 0, false};
  s[3].g = NAN;
  EXPECT_EQ(TrainDepthModel(s).status().code(), StatusCode::kInvalidInput);
  DepthTrainingOptions o;
  o.min_samples = 2;
  s[3].g = 4;
  EXPECT_EQ(TrainDepthModel(s, o).status().code(), StatusCode::kInvalidInput);
  auto m = TrainDepthModel(s);  // G rises monotonically: focus at the last sample
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(DepthFromSigma(*m, 1.0).status().code(), StatusCode::kRefused);  // no σ model
  EXPECT_EQ(DepthFromGradient(*m, NAN).status().code(), StatusCode::kInvalidInput);
}

}  // namespace
}  // namespace semvs::dfd
