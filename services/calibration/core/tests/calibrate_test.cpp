// Recovery of known parameters from synthetic corners (fixed seeds), each
// model, with and without distortion; degenerate inputs refused.
#include <gtest/gtest.h>

#include <cmath>

#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/synthetic.h"

namespace semvs::calibration {
namespace {

SyntheticSpec ParallelSpec(double noise_px, uint64_t seed = 7) {
  SyntheticSpec s;
  s.model = ProjectionModel::kParallel;
  s.truth.px = 4.485;  // 1000x at 512 px wide
  s.truth.py = 4.52;
  s.truth.u0 = s.truth.v0 = 255.5;
  s.pattern = PatternSpec{9, 7, 10.0};
  s.noise_px = noise_px;
  s.seed = seed;
  return s;
}

// A lens camera: strong tilts (Zhang needs them), like OpenCV's samples.
SyntheticSpec PerspectiveSpec(double noise_px, uint64_t seed = 11) {
  SyntheticSpec s;
  s.model = ProjectionModel::kPerspective;
  s.width = 640;
  s.height = 480;
  s.truth.px = 800;
  s.truth.py = 806;
  s.truth.u0 = 322;
  s.truth.v0 = 236;
  s.pattern = PatternSpec{9, 6, 25000.0};  // 25 mm squares
  s.depth_um = 600000;
  s.noise_px = noise_px;
  s.seed = seed;
  s.orientations.clear();
  const double deg[8][3] = {{0, 0, 0}, {10, 25, 0}, {-20, 0, 30}, {30, -30, 0},
                            {5, 0, -25}, {-10, 20, 20}, {15, -20, 25}, {0, 30, -15}};
  for (const auto& d : deg) {
    Pose6 p;
    p.rz_rad = d[0] * kDegToRad;
    p.rx_rad = d[1] * kDegToRad;
    p.ry_rad = d[2] * kDegToRad;
    s.orientations.push_back(p);
  }
  return s;
}

double RelErr(double est, double truth) { return std::abs(est - truth) / std::abs(truth); }

TEST(CalibrateTest, ParallelRecoversPixelSizeWithNoise) {
  const auto spec = ParallelSpec(0.3);
  CalibrationOptions opt;
  auto r = Calibrate(MakeSyntheticViews(spec), opt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(RelErr(r->intrinsics.px, spec.truth.px), 1e-3);
  EXPECT_LT(RelErr(r->intrinsics.py, spec.truth.py), 1e-3);
  // Euclidean RMS of 2-D Gaussian noise of σ per axis is σ·√2.
  EXPECT_NEAR(r->rms_px, 0.3 * std::sqrt(2.0), 0.05);
  EXPECT_FALSE(r->depth_observable);
  ASSERT_EQ(r->views.size(), spec.orientations.size());
  for (const auto& v : r->views) {
    EXPECT_FALSE(v.depth_estimated);
    EXPECT_EQ(v.camera_T_pattern.z_um, 0);
    EXPECT_LT(v.rms_px, 0.7);
  }
  ASSERT_TRUE(r->covariance_ok) << r->covariance_note;
  ASSERT_EQ(r->estimated, (std::vector<int>{kPx, kPy}));
  // The covariance is honest: the error is within 4 σ.
  EXPECT_LT(std::abs(r->intrinsics.px - spec.truth.px), 4 * r->stddev.px + 1e-12);
  EXPECT_GT(r->stddev.px, 0);
  EXPECT_DOUBLE_EQ(r->intrinsics.u0, 255.5);  // fixed, not estimated
}

TEST(CalibrateTest, ParallelNoiseFreeIsExact) {
  auto r = Calibrate(MakeSyntheticViews(ParallelSpec(0.0)), CalibrationOptions{});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(RelErr(r->intrinsics.px, 4.485), 1e-9);
  EXPECT_LT(r->rms_px, 1e-6);
}

TEST(CalibrateTest, ParallelRotationsAboutZOnlyStillCalibrate) {
  // No tilt: the factorisation is rank deficient and the init falls back.
  auto spec = ParallelSpec(0.2);
  for (auto& o : spec.orientations) o.rx_rad = o.ry_rad = 0;
  auto r = Calibrate(MakeSyntheticViews(spec), CalibrationOptions{});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(RelErr(r->intrinsics.px, spec.truth.px), 1e-3);
  EXPECT_LT(RelErr(r->intrinsics.py, spec.truth.py), 1e-3);
}

TEST(CalibrateTest, ParallelDistortionNearZeroWhenNoneSimulated) {
  CalibrationOptions opt;
  opt.distortion = DistortionTerms{true, true, true};
  const auto spec = ParallelSpec(0.2);
  auto r = Calibrate(MakeSyntheticViews(spec), opt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(RelErr(r->intrinsics.px, spec.truth.px), 1e-3);
  EXPECT_LT(MaxDistortionPx(r->model, r->intrinsics, 512, 512), 0.5);
  ASSERT_TRUE(r->covariance_ok);
  EXPECT_LT(std::abs(r->intrinsics.k1), 4 * r->stddev.k1);
  EXPECT_LT(std::abs(r->intrinsics.skew), 4 * r->stddev.skew);
}

TEST(CalibrateTest, ParallelRecoversSimulatedDistortion) {
  auto spec = ParallelSpec(0.1, 3);
  spec.truth.k1 = 3e-5;    // µm^-2: ~5 px at the pattern's corners
  spec.truth.skew = 0.05;  // px/µm
  spec.truth.s1 = 1e-5;
  spec.truth.s2 = -1.5e-5;
  CalibrationOptions opt;
  opt.distortion = DistortionTerms{true, true, true};
  auto r = Calibrate(MakeSyntheticViews(spec), opt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(RelErr(r->intrinsics.px, spec.truth.px), 1e-3);
  EXPECT_LT(RelErr(r->intrinsics.k1, spec.truth.k1), 0.05);
  EXPECT_LT(RelErr(r->intrinsics.skew, spec.truth.skew), 0.05);
  EXPECT_LT(RelErr(r->intrinsics.s1, spec.truth.s1), 0.1);
  EXPECT_LT(RelErr(r->intrinsics.s2, spec.truth.s2), 0.1);
  EXPECT_NEAR(r->rms_px, 0.1 * std::sqrt(2.0), 0.03);
  // Without the terms the same data fits badly.
  auto plain = Calibrate(MakeSyntheticViews(spec), CalibrationOptions{});
  ASSERT_TRUE(plain.ok());
  EXPECT_GT(plain->rms_px, 5 * r->rms_px);
}

TEST(CalibrateTest, PerspectiveRecoversIntrinsicsWithNoise) {
  const auto spec = PerspectiveSpec(0.2);
  CalibrationOptions opt;
  opt.model = ProjectionModel::kPerspective;
  std::vector<Eigen::Isometry3d> truth_poses;
  auto r = Calibrate(MakeSyntheticViews(spec, &truth_poses), opt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(RelErr(r->intrinsics.px, spec.truth.px), 5e-3);
  EXPECT_LT(RelErr(r->intrinsics.py, spec.truth.py), 5e-3);
  EXPECT_NEAR(r->intrinsics.u0, spec.truth.u0, 2.0);
  EXPECT_NEAR(r->intrinsics.v0, spec.truth.v0, 2.0);
  EXPECT_NEAR(r->rms_px, 0.2 * std::sqrt(2.0), 0.05);
  EXPECT_TRUE(r->depth_observable);
  EXPECT_TRUE(r->views[0].depth_estimated);
  EXPECT_LT(RelErr(r->views[0].camera_T_pattern.z_um, truth_poses[0].translation().z()), 5e-3);
}

TEST(CalibrateTest, PerspectiveRecoversRadialDistortion) {
  auto spec = PerspectiveSpec(0.1, 5);
  spec.truth.k1 = -0.25;
  CalibrationOptions opt;
  opt.model = ProjectionModel::kPerspective;
  opt.distortion.radial = true;
  auto r = Calibrate(MakeSyntheticViews(spec), opt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(RelErr(r->intrinsics.px, spec.truth.px), 5e-3);
  EXPECT_NEAR(r->intrinsics.k1, -0.25, 0.01);
  EXPECT_NEAR(r->rms_px, 0.1 * std::sqrt(2.0), 0.03);
}

TEST(CalibrateTest, PerspectiveAtHighMagnificationOnlyRatioIsObservable) {
  // A SEM at 2000x seen through a perspective model: Z ~ 10 mm, field 57 µm.
  SyntheticSpec s;
  s.model = ProjectionModel::kPerspective;
  const double p = 8.97;  // px/µm
  s.depth_um = 10000;
  s.truth.px = s.truth.py = p * s.depth_um;
  s.truth.u0 = s.truth.v0 = 255.5;
  s.pattern = PatternSpec{9, 7, 5.0};
  s.noise_px = 0.2;
  CalibrationOptions opt;
  opt.model = ProjectionModel::kPerspective;
  opt.perspective_depth_guess_um = 30000;  // a wrong guess: 3x the truth
  auto r = Calibrate(MakeSyntheticViews(s), opt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const double ratio = r->intrinsics.px / r->views[0].camera_T_pattern.z_um;
  EXPECT_LT(RelErr(ratio, p), 2e-3);  // p/Z recovered ...
  EXPECT_NEAR(r->rms_px, 0.2 * std::sqrt(2.0), 0.06);
}

TEST(CalibrateTest, HuberLossResistsAnOutlier) {
  auto views = MakeSyntheticViews(ParallelSpec(0.2, 9));
  views[2].image_px[10] += Eigen::Vector2d(40, -30);
  views[5].image_px[3] += Eigen::Vector2d(-35, 25);
  CalibrationOptions robust;
  robust.loss = RobustLoss::kHuber;
  robust.loss_scale_px = 1.0;
  auto r = Calibrate(views, robust);
  auto plain = Calibrate(views, CalibrationOptions{});
  ASSERT_TRUE(r.ok() && plain.ok());
  EXPECT_LT(RelErr(r->intrinsics.px, 4.485), 1e-3);
  EXPECT_GT(RelErr(plain->intrinsics.px, 4.485), RelErr(r->intrinsics.px, 4.485));
  EXPECT_GT(r->views[2].max_px, 30);  // the outlier is still visible in the report
}

TEST(CalibrateTest, TooFewViewsRefused) {
  auto views = MakeSyntheticViews(ParallelSpec(0.2));
  views.resize(2);
  auto r = Calibrate(views, CalibrationOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(r.status().message().find("too few views"), std::string::npos);
}

TEST(CalibrateTest, NoViewsRefused) {
  EXPECT_FALSE(Calibrate({}, CalibrationOptions{}).ok());
}

TEST(CalibrateTest, IdenticalViewsRefused) {
  auto spec = ParallelSpec(0.1);
  spec.orientations = std::vector<Pose6>(6, ThesisPoseSet(3)[2]);
  auto views = MakeSyntheticViews(spec);
  auto r = Calibrate(views, CalibrationOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("same pose"), std::string::npos) << r.status().ToString();
  // Reordering the corners of one view (a rotated grid labelling) does not fool it.
  std::reverse(views[1].object_um.begin(), views[1].object_um.end());
  EXPECT_FALSE(Calibrate(views, CalibrationOptions{}).ok());
}

TEST(CalibrateTest, TooFewPointsInAViewRefused) {
  auto views = MakeSyntheticViews(ParallelSpec(0.1));
  views[1].object_um.resize(3);
  views[1].image_px.resize(3);
  auto r = Calibrate(views, CalibrationOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("points"), std::string::npos);
}

TEST(CalibrateTest, MixedImageSizesRefused) {
  auto views = MakeSyntheticViews(ParallelSpec(0.1));
  views[3].width = 1024;
  EXPECT_FALSE(Calibrate(views, CalibrationOptions{}).ok());
}

TEST(CalibrateTest, NonFinitePointRefused) {
  auto views = MakeSyntheticViews(ParallelSpec(0.1));
  views[0].image_px[0].x() = NAN;
  EXPECT_FALSE(Calibrate(views, CalibrationOptions{}).ok());
}

TEST(CalibrateTest, InvalidOptionsRefused) {
  CalibrationOptions opt;
  opt.loss_scale_px = 0;
  std::string why;
  EXPECT_FALSE(opt.IsValid(&why));
  EXPECT_FALSE(why.empty());
  EXPECT_FALSE(Calibrate(MakeSyntheticViews(ParallelSpec(0.1)), opt).ok());
}

}  // namespace
}  // namespace semvs::calibration
