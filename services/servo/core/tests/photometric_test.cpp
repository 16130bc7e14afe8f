// Unit tests of the photometric feature, interaction matrix and laws on the
// analytic synthetic renderer (synthetic.h). The simulator-based finite
// difference and closed-loop tests are in sim_jacobian_test / closed_loop_test.
#include <gtest/gtest.h>

#include <cmath>

#include "semvs/servo/kinematic_stage.h"
#include "semvs/servo/photometric.h"
#include "synthetic.h"

namespace semvs::servo {
namespace {

using testing::RenderSynthetic;
using testing::NoiseTexture;

constexpr int kSize = 256;
constexpr double kPixelUm = 0.446;  // 1000x at 256 px wide (k = 0.00897 at 1024)

class PhotometricTest : public ::testing::Test {
 protected:
  PhotometricTest() : tex_(7, 300, 0.2, 1.5) {
    desired_frame_ = RenderSynthetic(tex_, kSize, kPixelUm, goal_);
    auto d = DesiredImage::Make(desired_frame_, feature_);
    EXPECT_TRUE(d.ok()) << d.status().ToString();
    desired_ = std::make_unique<DesiredImage>(*d);
  }
  Frame At(const Pose6& q) const { return RenderSynthetic(tex_, kSize, kPixelUm, q); }

  NoiseTexture tex_;
  Pose6 goal_;
  FeatureOptions feature_;
  Frame desired_frame_;
  std::unique_ptr<DesiredImage> desired_;
};

TEST_F(PhotometricTest, ZeroErrorGivesZeroTwist) {
  for (auto jac : {JacobianAt::kDesired, JacobianAt::kCurrent, JacobianAt::kMean}) {
    ServoOptions o;
    o.jacobian = jac;
    const ServoOutput out = ServoStep(desired_frame_, *desired_, o, ServoState{});
    ASSERT_TRUE(out.status.ok()) << out.status.ToString();
    EXPECT_EQ(out.twist.norm(), 0.0) << ToString(jac);
    EXPECT_EQ(out.diagnostics.error_sq_sum, 0.0);
    EXPECT_EQ(out.dof_mask, kDof5);
  }
}

TEST_F(PhotometricTest, PureXShiftGivesTwistDominatedByVx) {
  Pose6 q = goal_;
  q.x_um = 0.3;  // about 0.7 px
  ServoOptions o;
  o.dof_mask = kDofXyRz;  // the planar synthetic sample cannot show tilt
  const ServoOutput out = ServoStep(At(q), *desired_, o, ServoState{});
  ASSERT_TRUE(out.status.ok()) << out.status.ToString();
  const double L = desired_->characteristic_length_um();
  // The servo drives back towards the goal: vx < 0, about gain * 0.3 um/s.
  EXPECT_LT(out.twist[0], 0);
  EXPECT_NEAR(out.twist[0], -o.gain * 0.3, 0.03);
  EXPECT_LT(std::fabs(out.twist[1]), 0.05 * std::fabs(out.twist[0]));
  EXPECT_LT(std::fabs(out.twist[5]) * L, 0.05 * std::fabs(out.twist[0]));
}

TEST_F(PhotometricTest, InteractionMatrixMatchesFiniteDifferencesInPlane) {
  const Eigen::MatrixXd J = desired_->InteractionMatrix();
  // Central differences of the filtered renders for vx, vy (+-0.2 um, about
  // 0.45 px: the renderer's remap quantizes positions to 1/32 texel) and wz.
  struct Case { int dof; Pose6 delta; double step; };
  const double drz = 0.4 / (0.5 * kSize);  // 0.4 px at the edge
  const std::vector<Case> cases = {{0, {0.2, 0, 0, 0, 0, 0}, 0.2},
                                   {1, {0, 0.2, 0, 0, 0, 0}, 0.2},
                                   {5, {0, 0, 0, 0, 0, drz}, drz}};
  for (const auto& c : cases) {
    auto plus = desired_frame_, minus = desired_frame_;
    Pose6 qp = goal_, qm = goal_;
    qp.x_um += c.delta.x_um; qp.y_um += c.delta.y_um; qp.rz_rad += c.delta.rz_rad;
    qm.x_um -= c.delta.x_um; qm.y_um -= c.delta.y_um; qm.rz_rad -= c.delta.rz_rad;
    auto dp = DesiredImage::Make(At(qp), feature_);
    auto dm = DesiredImage::Make(At(qm), feature_);
    ASSERT_TRUE(dp.ok() && dm.ok());
    const cv::Mat fp = dp->FilteredImage(), fm = dm->FilteredImage();
    const int b = feature_.border_px;
    Eigen::VectorXd fd(J.rows());
    int i = 0;
    for (int y = b; y < kSize - b; ++y)
      for (int x = b; x < kSize - b; ++x, ++i)
        fd[i] = (fp.at<float>(y, x) - fm.at<float>(y, x)) / (2 * c.step);
    const Eigen::VectorXd an = J.col(c.dof);
    const double rel = (fd - an).norm() / fd.norm();
    EXPECT_LT(rel, 0.05) << "dof " << c.dof;
  }
  // The planar sample's tilt columns vanish: the pivot is on the surface.
  EXPECT_LT(J.col(3).norm(), 1e-6 * J.col(0).norm());
  EXPECT_LT(J.col(4).norm(), 1e-6 * J.col(0).norm());
  // Parallel model: v_z has a null column (eq. 3.13).
  EXPECT_EQ(J.col(2).norm(), 0.0);
}

TEST_F(PhotometricTest, FlatSampleTiltIsReportedWeaklyObservable) {
  Pose6 q = goal_;
  q.x_um = 0.2;
  const ServoOutput out = ServoStep(At(q), *desired_, ServoOptions{}, ServoState{});
  ASSERT_TRUE(out.status.ok());
  EXPECT_EQ(out.diagnostics.weak_dof_mask, kDofWx | kDofWy);
  EXPECT_EQ(out.diagnostics.singular_value_count, 5);
  EXPECT_GT(out.diagnostics.condition_number_raw, 1e6);
  // The Tikhonov floor keeps the damped matrix invertible and tilt still.
  EXPECT_LT(out.diagnostics.condition_number, 2e6);
  EXPECT_EQ(out.twist[3], 0.0);
  EXPECT_EQ(out.twist[4], 0.0);
}

TEST_F(PhotometricTest, XyRzOnlyIsWellConditioned) {
  Pose6 q = goal_;
  q.y_um = -0.2;
  ServoOptions o;
  o.dof_mask = kDofXyRz;
  const ServoOutput out = ServoStep(At(q), *desired_, o, ServoState{});
  ASSERT_TRUE(out.status.ok());
  EXPECT_EQ(out.diagnostics.weak_dof_mask, 0);
  EXPECT_LT(out.diagnostics.condition_number_raw, 20);
}

TEST_F(PhotometricTest, GaussNewtonEqualsLmWithZeroMu) {
  Pose6 q = goal_;
  q.x_um = 0.2; q.rz_rad = 0.002;
  ServoOptions lm, gn;
  lm.mu = 0;
  gn.law = ControlLaw::kGaussNewton;
  const Frame f = At(q);
  const ServoOutput a = ServoStep(f, *desired_, lm, ServoState{});
  const ServoOutput b = ServoStep(f, *desired_, gn, ServoState{});
  EXPECT_LT((a.twist - b.twist).norm(), 1e-12 * a.twist.norm());
  lm.mu = 0.5;  // heavy damping shrinks the step
  const ServoOutput c = ServoStep(f, *desired_, lm, ServoState{});
  EXPECT_LT(c.twist.norm(), a.twist.norm());
}

TEST_F(PhotometricTest, CurrentAndMeanJacobiansAgreeNearTheGoal) {
  Pose6 q = goal_;
  q.x_um = 0.15; q.y_um = -0.1;
  const Frame f = At(q);
  ServoOptions o;
  o.dof_mask = kDofXyRz;
  const Twist6 t_des = ServoStep(f, *desired_, o, ServoState{}).twist;
  o.jacobian = JacobianAt::kCurrent;
  const Twist6 t_cur = ServoStep(f, *desired_, o, ServoState{}).twist;
  o.jacobian = JacobianAt::kMean;
  const Twist6 t_mean = ServoStep(f, *desired_, o, ServoState{}).twist;
  EXPECT_LT((t_cur - t_des).head<2>().norm(), 0.15 * t_des.head<2>().norm());
  EXPECT_LT((t_mean - t_des).head<2>().norm(), 0.1 * t_des.head<2>().norm());
  // The mean (ESM-like) estimate of a pure translation is the most accurate.
  EXPECT_NEAR(t_mean[0], -o.gain * 0.15, 0.01);
  EXPECT_NEAR(t_mean[1], -o.gain * -0.1, 0.01);
}

TEST_F(PhotometricTest, WrongSizeFrameIsAnErrorWithZeroTwist) {
  Frame small = desired_frame_;
  small.image = desired_frame_.image(cv::Rect(0, 0, kSize - 1, kSize)).clone();
  const ServoOutput out = ServoStep(small, *desired_, ServoOptions{}, ServoState{});
  EXPECT_EQ(out.status.code(), StatusCode::kInvalidInput);
  EXPECT_NE(out.status.message().find("differs from the desired"), std::string::npos);
  EXPECT_EQ(out.twist.norm(), 0.0);
}

TEST_F(PhotometricTest, EmptyOrColourFrameIsAnError) {
  Frame f;
  EXPECT_EQ(ServoStep(f, *desired_, ServoOptions{}, ServoState{}).status.code(), StatusCode::kInvalidInput);
  f.image = cv::Mat(kSize, kSize, CV_8UC3, cv::Scalar::all(1));
  EXPECT_EQ(ServoStep(f, *desired_, ServoOptions{}, ServoState{}).status.code(), StatusCode::kInvalidInput);
}

TEST_F(PhotometricTest, InvalidOptionsAreRefusedByName) {
  ServoOptions o;
  o.gain = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("gain"), std::string::npos);
  // Absurd but finite values too (the DDS fuzz peer's SET_GAINS were obeyed).
  for (double g : {1e9, 1e300, 100.5}) {
    ServoOptions a;
    a.gain = g;
    EXPECT_FALSE(a.IsValid(&why)) << g;
  }
  ServoOptions m;
  m.mu = 1e300;
  EXPECT_FALSE(m.IsValid(&why));
  EXPECT_NE(why.find("mu"), std::string::npos);
  ServoOptions edge;
  edge.gain = 100;
  edge.mu = 1e6;
  EXPECT_TRUE(edge.IsValid(&why)) << why;
  EXPECT_EQ(ServoStep(desired_frame_, *desired_, o, ServoState{}).status.code(), StatusCode::kInvalidInput);
  o = ServoOptions{};
  o.perspective_tikhonov_relative = 1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("perspective_tikhonov_relative"), std::string::npos);
  o = ServoOptions{};
  o.perspective_hold_dof_ratio = o.weak_dof_ratio * 2;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("perspective_hold_dof_ratio"), std::string::npos);
  FeatureOptions f;
  f.border_px = 1;
  EXPECT_FALSE(f.IsValid(&why));
  EXPECT_FALSE(DesiredImage::Make(desired_frame_, f).ok());
  f = FeatureOptions{};
  f.camera_T_stage.linear() = Eigen::Vector3d(1, 1, -1).asDiagonal();  // a reflection
  EXPECT_FALSE(f.IsValid(&why));
  Frame no_scale = desired_frame_;
  no_scale.pixel_size_um = 0;
  EXPECT_FALSE(DesiredImage::Make(no_scale, feature_).ok());
}

TEST(PhotometricEdge, TexturelessDesiredImageIsRefused) {
  Frame f;
  f.image = cv::Mat(128, 128, CV_8U, cv::Scalar::all(120));
  f.pixel_size_um = 0.5;
  auto d = DesiredImage::Make(f, FeatureOptions{});
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), StatusCode::kRefused);
}

TEST_F(PhotometricTest, MaskRemovesPixels) {
  cv::Mat mask(kSize, kSize, CV_8U, cv::Scalar::all(0));
  mask(cv::Rect(0, 0, kSize / 2, kSize)).setTo(255);
  auto d = DesiredImage::Make(desired_frame_, feature_, cv::Mat(), mask);
  ASSERT_TRUE(d.ok());
  const int b = feature_.border_px;
  EXPECT_EQ(d->pixel_count(), (kSize / 2 - b) * (kSize - 2 * b));
  // Changing the masked-out half changes nothing.
  Frame f = desired_frame_;
  f.image(cv::Rect(kSize / 2 + 4, 0, kSize / 2 - 4, kSize)).setTo(0);
  const ServoOutput out = ServoStep(f, *d, ServoOptions{}, ServoState{});
  ASSERT_TRUE(out.status.ok());
  EXPECT_EQ(out.twist.norm(), 0.0);
  EXPECT_EQ(out.diagnostics.n_pixels, d->pixel_count());
  // A bad mask is refused.
  EXPECT_FALSE(DesiredImage::Make(desired_frame_, feature_, cv::Mat(), cv::Mat(3, 3, CV_8U)).ok());
  EXPECT_FALSE(DesiredImage::Make(desired_frame_, feature_, cv::Mat(), cv::Mat::zeros(kSize, kSize, CV_8U)).ok());
}

TEST_F(PhotometricTest, ClosedLoopOnSyntheticSampleConvergesInXyRz) {
  // x, y, rz from a start inside the fine basin; LM law at the desired pose.
  Pose6 q{2.0, -1.5, 0, 0, 0, 1.5 * kDegToRad};
  ServoOptions o;
  o.dof_mask = kDofXyRz;
  o.gain = 0.8;
  ServoState state;
  ServoWorkspace ws;
  for (int it = 0; it < 40; ++it) {
    const ServoOutput out = ServoStep(At(q), *desired_, o, state, &ws);
    ASSERT_TRUE(out.status.ok()) << out.status.ToString();
    q = ApplyTwist(q, out.twist, o.period_s, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    state = out.next_state;
  }
  EXPECT_LT(std::fabs(q.x_um), 0.05 * kPixelUm);
  EXPECT_LT(std::fabs(q.y_um), 0.05 * kPixelUm);
  EXPECT_LT(std::fabs(q.rz_rad) * 0.5 * kSize, 0.05);
}

TEST(PhotometricNames, ParseAndPrint) {
  ControlLaw l;
  EXPECT_TRUE(Parse("gn", &l));
  EXPECT_EQ(l, ControlLaw::kGaussNewton);
  EXPECT_FALSE(Parse("newton", &l));
  JacobianAt j;
  EXPECT_TRUE(Parse("mean", &j));
  EXPECT_EQ(j, JacobianAt::kMean);
  EXPECT_EQ(DofMaskToString(kDof5), "vx,vy,wx,wy,wz");
}

}  // namespace
}  // namespace semvs::servo
