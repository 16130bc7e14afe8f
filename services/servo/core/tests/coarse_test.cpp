#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "semvs/servo/kinematic_stage.h"
#include "semvs/servo/photometric.h"
#include "synthetic.h"

namespace semvs::servo {
namespace {

using testing::RenderSynthetic;
using testing::NoiseTexture;

constexpr int kSize = 256;
constexpr double kPixelUm = 0.446;

// current = desired rotated by phi about the centre, then shifted by t (px),
// exactly the convention of CoarseEstimate.
cv::Mat Warp(const cv::Mat& img, double phi, cv::Point2d t) {
  const double c = 0.5 * (img.cols - 1), cp = std::cos(phi), sp = std::sin(phi);
  cv::Mat M = (cv::Mat_<double>(2, 3) << cp, -sp, c + t.x - (cp * c - sp * c), sp, cp, c + t.y - (sp * c + cp * c));
  cv::Mat out;
  cv::warpAffine(img, out, M, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}

TEST(CoarseAlign, RecoversKnownRotationAndShift) {
  const NoiseTexture tex(3, 300, 0.2, 1.2);
  const Frame des = RenderSynthetic(tex, kSize, kPixelUm, Pose6{});
  const double phis[] = {0.0, 4 * kDegToRad, -8 * kDegToRad};
  // Moderate shifts only: warpAffine fills the uncovered band by reflection,
  // which does not turn with the image (far starts: the render-based test).
  const cv::Point2d shifts[] = {{0, 0}, {25.3, -12.6}, {-18, 14}};
  for (double phi : phis)
    for (auto t : shifts) {
      const cv::Mat cur = Warp(des.image, phi, t);
      auto est = CoarseAlign(cur, des.image, CoarseOptions{});
      ASSERT_TRUE(est.ok()) << est.status().ToString();
      EXPECT_NEAR(est->rotation_rad, phi, 0.25 * kDegToRad) << phi << " " << t;
      EXPECT_NEAR(est->shift_px.x(), t.x, 2.0) << phi << " " << t;
      EXPECT_NEAR(est->shift_px.y(), t.y, 2.0) << phi << " " << t;
    }
}

TEST(CoarseAlign, RefusesUnrelatedImages) {
  cv::Mat a(kSize, kSize, CV_32F), b(kSize, kSize, CV_32F);
  cv::RNG rng(5);
  rng.fill(a, cv::RNG::NORMAL, 128, 20);
  rng.fill(b, cv::RNG::NORMAL, 128, 20);
  const CoarseOptions o;
  auto est = CoarseAlign(a, b, o);
  EXPECT_FALSE(est.ok());
  EXPECT_EQ(est.status().code(), StatusCode::kRefused);
  EXPECT_FALSE(CoarseAlign(a, cv::Mat(), o).ok());
  EXPECT_FALSE(CoarseAlign(a, b(cv::Rect(0, 0, 100, 100)), o).ok());
}

TEST(CoarseAlign, TwistBringsAFarStartNearTheGoal) {
  // 30 % of the field of view in x-y and 8 degrees: far outside the fine
  // basin; one coarse step lands within a few pixels and half a degree, a
  // second (as ServoStep takes while above its triggers) within a pixel.
  const NoiseTexture tex(11, 300, 0.2, 1.2);
  auto desired = DesiredImage::Make(RenderSynthetic(tex, kSize, kPixelUm, Pose6{}), FeatureOptions{});
  ASSERT_TRUE(desired.ok());
  const double fov = kSize * kPixelUm;
  Pose6 q{0.3 * fov, -0.25 * fov, 0, 0, 0, 8 * kDegToRad};
  for (int step = 0; step < 2; ++step) {
    const cv::Mat cur = RenderSynthetic(tex, kSize, kPixelUm, q).image;
    auto est = CoarseAlign(cur, desired->FilteredImage(), CoarseOptions{});
    ASSERT_TRUE(est.ok()) << est.status().ToString();
    q = ApplyTwist(q, CoarseTwist(*est, *desired, 1.0), 1.0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    const double tol_px = step == 0 ? 3 : 1, tol_deg = step == 0 ? 0.6 : 0.15;
    EXPECT_LT(std::hypot(q.x_um, q.y_um), tol_px * kPixelUm) << step << ": " << q.ToStringDegrees();
    EXPECT_LT(std::fabs(q.rz_rad), tol_deg * kDegToRad) << step << ": " << q.ToStringDegrees();
  }
}

TEST(CoarseAlign, ServoStepTakesCoarseStepsThenFine) {
  const NoiseTexture tex(11, 300, 0.2, 1.2);
  const Frame des_frame = RenderSynthetic(tex, kSize, kPixelUm, Pose6{});
  auto desired = DesiredImage::Make(des_frame, FeatureOptions{});
  ASSERT_TRUE(desired.ok());
  ServoOptions o;
  o.coarse.enabled = true;
  o.dof_mask = kDofXyRz;
  Pose6 q{20, 15, 0, 0, 0, -6 * kDegToRad};
  ServoState state;
  const ServoOutput first = ServoStep(RenderSynthetic(tex, kSize, kPixelUm, q), *desired, o, state);
  ASSERT_TRUE(first.status.ok());
  EXPECT_EQ(first.phase, ServoPhase::kCoarse);
  EXPECT_EQ(first.next_state.coarse_steps, 1);
  // At the goal the coarse stage declares itself done and the fine law runs.
  const ServoOutput at_goal = ServoStep(des_frame, *desired, o, state);
  EXPECT_EQ(at_goal.phase, ServoPhase::kFine);
  EXPECT_TRUE(at_goal.next_state.coarse_done);
  EXPECT_EQ(at_goal.twist.norm(), 0.0);
}

// Issue 16, §5.2.2: offsets of up to half the field in x and y together
// (a quarter of the frame overlaps) and +-15 degrees, found in one call with
// a confidence; a sample the desired view does not contain is refused.
TEST(CoarseAlign, RecoversHalfFieldOffsetsAndFifteenDegrees) {
  const NoiseTexture tex(5, 600, 0.2, 1.2);
  const Frame des = RenderSynthetic(tex, kSize, kPixelUm, Pose6{});
  const double fov = kSize * kPixelUm;
  struct Case {
    double fx, fy, deg;
  };
  for (const Case c : {Case{0.5, 0.0, 0}, Case{0.0, -0.5, 3}, Case{0.26, 0.5, -15}, Case{-0.45, 0.45, 15},
                       Case{0.5, 0.5, 2}}) {
    const Pose6 q{c.fx * fov, c.fy * fov, 0, 0, 0, c.deg * kDegToRad};
    auto est = CoarseAlign(RenderSynthetic(tex, kSize, kPixelUm, q).image, des.image, CoarseOptions{});
    ASSERT_TRUE(est.ok()) << c.fx << " " << c.fy << " " << c.deg << ": " << est.status().ToString();
    auto desired = DesiredImage::Make(des, FeatureOptions{});
    ASSERT_TRUE(desired.ok());
    const Pose6 after = ApplyTwist(q, CoarseTwist(*est, *desired, 1.0), 1.0, Eigen::Vector3d::Zero(),
                                   Eigen::Vector3d::Zero());
    EXPECT_LT(std::hypot(after.x_um, after.y_um), 3 * kPixelUm) << c.fx << " " << c.fy << " " << c.deg;
    EXPECT_LT(std::fabs(after.rz_rad), 0.6 * kDegToRad) << c.fx << " " << c.fy << " " << c.deg;
    EXPECT_GT(est->confidence, 0.5);
    EXPECT_NEAR(est->overlap, (1 - std::fabs(c.fx)) * (1 - std::fabs(c.fy)), 0.12);
  }
}

TEST(CoarseAlign, RefusesAViewItCannotMatch) {
  const NoiseTexture tex(5, 600, 0.2, 1.2);
  const Frame des = RenderSynthetic(tex, kSize, kPixelUm, Pose6{});
  const double fov = kSize * kPixelUm;
  // Beyond the frame: no overlap with the taught view at all.
  const Pose6 far{1.3 * fov, 0.2 * fov, 0, 0, 0, 0};
  auto est = CoarseAlign(RenderSynthetic(tex, kSize, kPixelUm, far).image, des.image, CoarseOptions{});
  ASSERT_FALSE(est.ok());
  EXPECT_EQ(est.status().code(), StatusCode::kRefused) << est.status().ToString();
  // Another sample entirely.
  const NoiseTexture other(99, 600, 0.2, 1.2);
  auto est2 = CoarseAlign(RenderSynthetic(other, kSize, kPixelUm, Pose6{}).image, des.image, CoarseOptions{});
  ASSERT_FALSE(est2.ok());
  EXPECT_EQ(est2.status().code(), StatusCode::kRefused);
}

}  // namespace
}  // namespace semvs::servo
