#include "semvs/dfd/gradient.h"

#include <cmath>

#include <gtest/gtest.h>

#include "test_images.h"

namespace semvs::dfd {
namespace {

GradientOptions NoRefusal() {
  GradientOptions o;
  o.refuse_textureless = false;
  return o;
}

TEST(Gradient, GEqualsTenengrad) {
  const cv::Mat img = testing::To8U(testing::Blur(testing::Texture(64, 1), 1.0));
  auto f = ComputeGradientFeature(img, {}, NoRefusal());
  auto t = Sharpness(img, {}, SharpnessFunction::kTenengrad);
  ASSERT_TRUE(f.ok() && t.ok());
  EXPECT_NEAR(f->g, t->value, 1e-6 * t->value);
  EXPECT_EQ(f->pixel_count, 62 * 62);
  EXPECT_DOUBLE_EQ(f->g_per_pixel, f->g / (62 * 62));
}

// ∂G/∂(σ²) from the heat-equation identity against central differences of G
// over images blurred with known Gaussians (eq. 4.26–4.30).
TEST(Gradient, DgDsigmaSqMatchesFiniteDifferencesOnGaussianBlur) {
  const cv::Mat tex = testing::Texture(256, 7);
  for (double sigma : {1.5, 2.5, 4.0}) {
    const double h = 0.05;
    auto gm = ComputeGradientFeature(testing::Blur(tex, sigma - h), {}, NoRefusal());
    auto g0 = ComputeGradientFeature(testing::Blur(tex, sigma), {}, NoRefusal());
    auto gp = ComputeGradientFeature(testing::Blur(tex, sigma + h), {}, NoRefusal());
    ASSERT_TRUE(gm.ok() && g0.ok() && gp.ok());
    const double fd = (gp->g - gm->g) / ((sigma + h) * (sigma + h) - (sigma - h) * (sigma - h));
    EXPECT_LT(g0->dg_dsigma_sq_px2, 0.0);
    EXPECT_NEAR(g0->dg_dsigma_sq_px2 / fd, 1.0, 0.06) << "sigma " << sigma;
    EXPECT_NEAR(g0->DgDsigma(sigma), 2 * sigma * g0->dg_dsigma_sq_px2, 1e-9);
  }
}

TEST(Gradient, AnalyticJacobianChainRule) {
  const cv::Mat tex = testing::Texture(128, 8);
  BlurModel m;
  m.focus_z_um = 0;
  m.slope_px_per_um = 0.02;
  m.sigma0_px = 0.0;
  ASSERT_TRUE(m.IsValid(nullptr));
  const double z = -100, dz = 1.0;  // σ = 2 px, below focus
  auto at = [&](double zz) { return ComputeGradientFeature(testing::Blur(tex, m.SigmaPx(zz)), {}, NoRefusal()); };
  auto f0 = at(z), fp = at(z + dz), fm = at(z - dz);
  ASSERT_TRUE(f0.ok() && fp.ok() && fm.ok());
  const double fd = (fp->g - fm->g) / (2 * dz);
  const double lg = AnalyticJacobian(*f0, m, z);
  EXPECT_GT(fd, 0);  // G grows towards the focus
  EXPECT_NEAR(lg / fd, 1.0, 0.06);
  // eq. 4.25 form with k = ∂σ/∂Z = −slope below focus.
  EXPECT_NEAR(AnalyticJacobianFromSigma(*f0, m.SigmaPx(z), -m.slope_px_per_um), lg, 1e-6 * std::abs(lg));
}

TEST(Gradient, OpticsBlurModel) {
  // α = 90 µm / 10 mm = 9 mrad; p = 4.485 px/µm → slope = ½ α p.
  const BlurModel m = BlurModel::FromOptics(90, 10, 4.485, 0.0, 5.0);
  EXPECT_NEAR(m.slope_px_per_um, 0.5 * 0.009 * 4.485, 1e-12);
  EXPECT_NEAR(m.SigmaPx(5.0 + 120), 120 * m.slope_px_per_um, 1e-9);
  EXPECT_NEAR(m.DsigmaSqDz(5.0), 0.0, 1e-15);
  EXPECT_THROW(BlurModel::FromOptics(0, 10, 1, 0, 0), InputError);
}

TEST(Gradient, TextureLessFrameIsRefusedAsNoFocusInformation) {
  cv::Mat flat(64, 64, CV_8U, cv::Scalar(120));
  auto r = ComputeGradientFeature(flat);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
  EXPECT_EQ(r.status().message().rfind("no focus information", 0), 0u) << r.status().message();
}

TEST(Gradient, PureNoiseIsRefusedAsNoFocusInformation) {
  cv::Mat flat(128, 128, CV_32F, cv::Scalar(120));
  auto r = ComputeGradientFeature(testing::To8U(testing::AddNoise(flat, 6.0, 3)));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
  EXPECT_NE(r.status().message().find("noise level"), std::string::npos);
}

TEST(Gradient, SaturatedFrameIsRefused) {
  cv::Mat img = testing::To8U(testing::Texture(64, 4) * 4.0);  // mostly clipped at 0/255
  auto r = ComputeGradientFeature(img);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("saturated"), std::string::npos);
}

TEST(Gradient, NoisyTexturedFrameIsAccepted) {
  const cv::Mat img = testing::To8U(testing::AddNoise(testing::Blur(testing::Texture(128, 4), 2.0), 3.0, 5));
  auto r = ComputeGradientFeature(img);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_GT(r->texture_ratio, 2.0);
}

TEST(Gradient, BadInput) {
  EXPECT_EQ(ComputeGradientFeature(cv::Mat()).status().code(), StatusCode::kInvalidInput);
  cv::Mat img(32, 32, CV_8U, cv::Scalar(1));
  EXPECT_EQ(ComputeGradientFeature(img, cv::Rect(30, 30, 8, 8)).status().code(), StatusCode::kInvalidInput);
  EXPECT_EQ(ComputeGradientFeature(img, cv::Rect(0, 0, 3, 3)).status().code(), StatusCode::kInvalidInput);
  GradientOptions o;
  o.max_saturated_fraction = 0;
  EXPECT_EQ(ComputeGradientFeature(img, {}, o).status().code(), StatusCode::kInvalidInput);
}

TEST(Gradient, WorkspaceGivesIdenticalResults) {
  const cv::Mat img = testing::To8U(testing::Blur(testing::Texture(96, 2), 1.2));
  GradientWorkspace ws;
  auto a = ComputeGradientFeature(img, {}, NoRefusal(), &ws);
  auto b = ComputeGradientFeature(img, {}, NoRefusal(), &ws);
  auto c = ComputeGradientFeature(img, {}, NoRefusal());
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->g, b->g);
  EXPECT_EQ(a->g, c->g);
  EXPECT_EQ(a->dg_dsigma_sq_px2, c->dg_dsigma_sq_px2);
}

// ---- rational models ----

TEST(Rational, QuadraticOverQuadraticRecoversModelAndDerivative) {
  // G(Z) = (p0 + p1 Z + p2 Z²)/(q0 + q1 Z + Z²), peaked near Z = 0.
  auto truth = [](double z) { return (3000.0 + 2.0 * z + 0.5 * z * z) / (1500.0 + 1.0 * z + z * z); };
  std::vector<double> z, g;
  for (double zz = -150; zz <= 0; zz += 5) {
    z.push_back(zz);
    g.push_back(truth(zz));
  }
  RationalFitOptions o;
  o.form = RationalForm::kQuadraticOverQuadratic;
  o.tikhonov_lambda = 0;
  auto m = FitRational(z, g, o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_LT(m->rms_residual, 1e-6);
  for (double zz : {-140.0, -75.0, -12.0}) {
    EXPECT_NEAR(m->Evaluate(zz), truth(zz), 1e-6);
    const double fd = (truth(zz + 1e-3) - truth(zz - 1e-3)) / 2e-3;
    EXPECT_NEAR(m->Derivative(zz), fd, 1e-6 + 1e-4 * std::abs(fd));
    // Derivative vs finite differences of the fitted model itself (eq. 4.34 check).
    const double fdm = (m->Evaluate(zz + 1e-3) - m->Evaluate(zz - 1e-3)) / 2e-3;
    EXPECT_NEAR(m->Derivative(zz), fdm, 1e-7 + 1e-5 * std::abs(fdm));
  }
  // Solve inverts Evaluate.
  bool found = false;
  for (double r : m->Solve(truth(-60))) found |= std::abs(r + 60) < 1e-4;
  EXPECT_TRUE(found);
  auto back = RationalModel::Deserialize(m->Serialize());
  ASSERT_TRUE(back.ok());
  EXPECT_DOUBLE_EQ(back->Evaluate(-33), m->Evaluate(-33));
}

TEST(Rational, InverseQuadraticRecoversModelAndDerivative) {
  auto truth = [](double z) { return 1.0 / (0.2 + 0.01 * z + 0.0004 * z * z); };
  std::vector<double> z, s;
  for (double zz = 20; zz <= 200; zz += 10) {
    z.push_back(zz);
    s.push_back(truth(zz));
  }
  auto m = FitRational(z, s, {RationalForm::kInverseQuadratic, 0.0, 0});
  ASSERT_TRUE(m.ok());
  for (double zz : {25.0, 100.0, 190.0}) {
    EXPECT_NEAR(m->Evaluate(zz) / truth(zz), 1.0, 1e-9);
    const double fd = (m->Evaluate(zz + 1e-3) - m->Evaluate(zz - 1e-3)) / 2e-3;
    EXPECT_NEAR(m->Derivative(zz), fd, 1e-6 * std::max(1.0, std::abs(fd)));  // eq. 4.42
  }
}

TEST(Rational, TikhonovShrinksAnIllConditionedFit) {
  // Three nearly identical samples: plain LS is refused/degenerate, Tikhonov gives a finite model.
  std::vector<double> z = {-100, -99.9, -99.8, -99.7}, g = {1.0, 1.001, 1.002, 1.003};
  RationalFitOptions o;
  o.form = RationalForm::kInverseQuadratic;
  o.tikhonov_lambda = 1e-3;
  auto m = FitRational(z, g, o);
  ASSERT_TRUE(m.ok());
  EXPECT_TRUE(std::isfinite(m->Derivative(-99.8)));
  EXPECT_NEAR(m->Evaluate(-99.8), 1.002, 1e-3);
}

TEST(Rational, BadInput) {
  std::vector<double> z = {1, 2, 3}, g = {1, 2, 3};
  EXPECT_EQ(FitRational(z, g).status().code(), StatusCode::kInvalidInput);  // 3 < 4 samples
  std::vector<double> z2 = {1, 2, 3, 4, 5}, g2 = {1, 2, 0, 4, 5};
  EXPECT_EQ(FitRational(z2, g2).status().code(), StatusCode::kInvalidInput);  // y ≤ 0
  std::vector<double> g3 = {1, 2};
  EXPECT_EQ(FitRational(z2, g3).status().code(), StatusCode::kInvalidInput);
  std::vector<double> same = {2, 2, 2, 2, 2};
  EXPECT_EQ(FitRational(same, z2).status().code(), StatusCode::kRefused);
}

TEST(Rational, DynamicJacobianFollowsTheTrueSlope) {
  auto truth = [](double z) { return 1.0 / (1.0 + 2e-4 * z * z); };  // eq. 4.40 form, peak at 0
  std::vector<ZGSample> history;
  for (double z = -340; z <= -60; z += 20) history.push_back({z, truth(z)});
  auto lg = RationalJacobian(history, -60, {RationalForm::kInverseQuadratic, 1e-9, 0}, 8);
  ASSERT_TRUE(lg.ok());
  const double fd = (truth(-60 + 1e-3) - truth(-60 - 1e-3)) / 2e-3;
  EXPECT_NEAR(*lg / fd, 1.0, 1e-3);
}

}  // namespace
}  // namespace semvs::dfd
