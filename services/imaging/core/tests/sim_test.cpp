// Physics tests of the simulator. Every measurement here uses simple metrics
// written in this file (gradient energy, phase correlation, brute-force scale
// and blur fits), never the dfd/servo/tracker code the simulator is used to test.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "semvs/common/check.h"
#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"

namespace semvs::sim {
namespace {

// A small flat textured scenario (fast to build): membrane without relief.
Scenario FlatScenario(int size_px = 256) {
  MembraneOptions mo;
  mo.size_um = 260;
  mo.relief_um = 0;
  mo.wrinkle_height_um = 0;
  mo.debris = 300;
  Scenario sc;
  sc.name = "flat-test";
  sc.sample = MakeMembrane(mo);
  sc.column.width = sc.column.height = size_px;
  sc.camera_T_stage = DefaultCameraTStage(sc.physics.nominal_wd_mm);
  return sc;
}

// Mean squared forward difference of the noise-free grey signal: a plain
// sharpness metric, independent of the dfd service.
double GradientEnergy(const cv::Mat& signal) {
  cv::Mat dx = signal(cv::Rect(1, 0, signal.cols - 1, signal.rows)) - signal(cv::Rect(0, 0, signal.cols - 1, signal.rows));
  cv::Mat dy = signal(cv::Rect(0, 1, signal.cols, signal.rows - 1)) - signal(cv::Rect(0, 0, signal.cols, signal.rows - 1));
  return cv::mean(dx.mul(dx))[0] + cv::mean(dy.mul(dy))[0];
}

Pose6 AtZ(double z_um) {
  Pose6 p;
  p.z_um = z_um;
  return p;
}

// ------------------------------------------------------------ determinism

TEST(SimDeterminism, SameSeedSameBytesDifferentSeedDifferentNoise) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  const Pose6 pose = AtZ(40);
  const cv::Mat a = scope.Render(pose, sc.column, 42).frame.image;
  const cv::Mat b = scope.Render(pose, sc.column, 42).frame.image;
  const cv::Mat c = scope.Render(pose, sc.column, 43).frame.image;
  ASSERT_EQ(a.total(), b.total());
  EXPECT_EQ(0, std::memcmp(a.data, b.data, a.total())) << "same seed must give the same bytes";
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.5 * a.total()) << "different seeds must differ in the noise";
  // And a second Microscope on the same scenario agrees byte for byte.
  const Microscope scope2(sc);
  const cv::Mat d = scope2.Render(pose, sc.column, 42).frame.image;
  EXPECT_EQ(0, std::memcmp(a.data, d.data, a.total()));
}

// A frame scanned while the stage moves: each band is at the stage pose of
// its own scan time (continuous servoing sees a sheared frame); at rest the
// bytes are Render's.
TEST(SimMotion, BandsFollowTheStageDuringTheScan) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  const auto still = [](double) { return AtZ(0); };
  const cv::Mat a = scope.Render(AtZ(0), sc.column, 7).frame.image;
  const cv::Mat b = scope.RenderDuringMotion(still, sc.column, 7).frame.image;
  EXPECT_EQ(0, std::memcmp(a.data, b.data, a.total())) << "at rest: Render's bytes";
  const double frame_s = sc.column.FrameTimeS();
  const double vx = 20 / frame_s;  // 20 um over one frame
  const auto moving = [&](double t) {
    Pose6 p;
    p.x_um = vx * t;
    return p;
  };
  const SimImage m = scope.RenderDuringMotion(moving, sc.column, 7, 0, 8);
  EXPECT_DOUBLE_EQ(m.frame.stage_pose->x_um, 0) << "stamped with the pose at scan start";
  const int h = sc.column.height, w = sc.column.width;
  const cv::Rect last(0, 7 * h / 8, w, h - 7 * h / 8);
  const double t_last = frame_s * 0.5 * (7 * h / 8 + h) / h;
  const cv::Mat at_last = scope.Render(moving(t_last), sc.column, 7).signal;
  const cv::Mat at_start = scope.Render(moving(0), sc.column, 7).signal;
  EXPECT_LT(cv::norm(m.signal(last), at_last(last), cv::NORM_L1), 1e-6 * last.area())
      << "the last band shows the stage where it was when those lines were scanned";
  EXPECT_GT(cv::norm(m.signal(last), at_start(last), cv::NORM_L1), 1.0 * last.area())
      << "and not where it was at scan start";
  EXPECT_THROW(scope.RenderDuringMotion(moving, sc.column, 7, 0, 0), InputError);
}

TEST(SimDeterminism, BytesDoNotDependOnTheThreadCount) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const cv::Mat serial = scope.Render(AtZ(60), sc.column, 5).frame.image;
  cv::setNumThreads(threads);
  const cv::Mat parallel = scope.Render(AtZ(60), sc.column, 5).frame.image;
  EXPECT_EQ(0, std::memcmp(serial.data, parallel.data, serial.total()));
}

TEST(SimDeterminism, ScenarioLoadsAreIdentical) {
  const Scenario s1 = LoadScenario("thesis-sem-1000x");
  const Scenario s2 = LoadScenario("thesis-sem-1000x");
  ColumnState col = s1.column;
  col.width = col.height = 128;
  const cv::Mat a = Microscope(s1).Render(s1.goal_pose, col, 7).frame.image;
  const cv::Mat b = Microscope(s2).Render(s2.goal_pose, col, 7).frame.image;
  EXPECT_EQ(0, std::memcmp(a.data, b.data, a.total()));
}

// ------------------------------------------------------------ defocus

TEST(SimDefocus, SharpnessFallsMonotonicallyOnBothSidesOfFocus) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  std::vector<double> g;
  const std::vector<double> z_um = {-200, -150, -100, -60, -30, 0, 30, 60, 100, 150, 200};
  for (double z : z_um) g.push_back(GradientEnergy(scope.RenderNoiseFree(AtZ(z), sc.column).signal));
  const size_t focus = 5;  // z = 0: the surface at Z_c = W
  for (size_t i = 0; i < focus; ++i) EXPECT_LT(g[i], g[i + 1]) << "below focus, z=" << z_um[i];
  for (size_t i = focus; i + 1 < g.size(); ++i) EXPECT_GT(g[i], g[i + 1]) << "above focus, z=" << z_um[i];
}

TEST(SimDefocus, BestFocusWorkingDistanceIsTheTrueOne) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  const Pose6 pose = AtZ(73);  // surface at Z_c = 10 mm - 73 um
  const double truth_mm = scope.InFocusWorkingDistanceMm(pose);
  EXPECT_NEAR(truth_mm, 10.0 - 0.073, 1e-9);
  double best_wd = 0, best_g = -1;
  for (double wd = truth_mm - 0.060; wd <= truth_mm + 0.0601; wd += 0.004) {
    ColumnState col = sc.column;
    col.working_distance_mm = wd;
    const double g = GradientEnergy(scope.RenderNoiseFree(pose, col).signal);
    if (g > best_g) best_g = g, best_wd = wd;
  }
  EXPECT_NEAR(best_wd, truth_mm, 0.0021) << "sharpest WD (4 um steps) vs the true one";
}

// Fits the blur between the in-focus and a defocused render by brute force
// over Gaussian sigmas (px); returns the sigma with the least SSD.
double FitBlurSigmaPx(const cv::Mat& sharp, const cv::Mat& blurred) {
  const cv::Rect roi(24, 24, sharp.cols - 48, sharp.rows - 48);
  double best_s = 0, best_e = 1e300;
  for (double s = 0.05; s <= 4.0; s += 0.01) {
    cv::Mat b;
    cv::GaussianBlur(sharp, b, cv::Size(0, 0), s);
    const double e = cv::norm(b(roi), blurred(roi), cv::NORM_L2SQR);
    if (e < best_e) best_e = e, best_s = s;
  }
  return best_s;
}

TEST(SimDefocus, BlurSigmaAndDepthOfFieldFollowTheConeModel) {
  // 512 px at 1000x: p = 4.485 px/um, alpha = 90 um / 10 mm.
  Scenario sc = FlatScenario(512);
  const Microscope scope(sc);
  const ColumnState& col = sc.column;
  EXPECT_NEAR(scope.PixelsPerUm(col), 4.485, 1e-3);
  // Eq. 1.2: D = 2 s / alpha = 2 * 0.22297 / 0.009 = 49.5 um.
  EXPECT_NEAR(scope.DepthOfFieldUm(col), 2.0 / 4.485 / 0.009, 0.05);
  const cv::Mat sharp = scope.RenderNoiseFree(AtZ(0), col).signal;
  // 120 um of defocus: sigma = 0.5 alpha 120 p = 2.42 px (PHYSICS.md: 2-3 px).
  const double s120 = FitBlurSigmaPx(sharp, scope.RenderNoiseFree(AtZ(120), col).signal);
  EXPECT_NEAR(s120, 2.42, 0.12);
  EXPECT_NEAR(scope.DefocusSigmaPx(col, 10000 - 120), 2.42, 0.01);
  // At the edge of the depth of field (|dZ| = D/2) the blur sigma is half a
  // pixel: the blur diameter 2 sigma equals the pixel size (eq. 1.2 reading).
  const double half_dof = 0.5 * scope.DepthOfFieldUm(col);
  const double s_edge = FitBlurSigmaPx(sharp, scope.RenderNoiseFree(AtZ(half_dof), col).signal);
  EXPECT_NEAR(s_edge, 0.5, 0.1) << "tolerance: the layered blur and the fit are within 0.1 px";
  // Symmetric on the other side of focus.
  const double s_edge_neg = FitBlurSigmaPx(sharp, scope.RenderNoiseFree(AtZ(-half_dof), col).signal);
  EXPECT_NEAR(s_edge_neg, s_edge, 0.05);
}

TEST(SimDefocus, TiltedSampleIsBlurredUnevenly) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  Pose6 pose = AtZ(100);
  pose.ry_rad = 5 * kDegToRad;  // one side of the frame rises, the other falls
  const SimImage img = scope.RenderNoiseFree(pose, sc.column);
  const int w = sc.column.width;
  // Depth varies linearly across the frame by tan(5 deg) * FOV.
  const double fov_um = w / scope.PixelsPerUm(sc.column);
  const float dz = img.depth_um.at<float>(128, w - 1) - img.depth_um.at<float>(128, 0);
  EXPECT_NEAR(std::abs(dz), std::tan(5 * kDegToRad) * fov_um * (w - 1) / w, 0.05);
  // Each pixel's blur follows its own depth (cone model), so the two sides
  // of the frame differ (100 um +- 5 um of defocus).
  for (int u : {0, 64, 128, 192, w - 1}) {
    EXPECT_NEAR(img.sigma_px.at<float>(128, u), scope.DefocusSigmaPx(sc.column, img.depth_um.at<float>(128, u)), 1e-4);
  }
  const float left = img.sigma_px.at<float>(128, 0), right = img.sigma_px.at<float>(128, w - 1);
  EXPECT_NEAR(std::abs(left - right), 0.5 * 0.009 * std::abs(dz) * scope.PixelsPerUm(sc.column), 0.002);
  // And the image shows it: relative to an untilted render at the mean
  // defocus, the more blurred half loses gradient energy, the other gains.
  const cv::Mat flat = scope.RenderNoiseFree(AtZ(100), sc.column).signal;
  const cv::Rect lhalf(8, 8, w / 2 - 16, w - 16), rhalf(w / 2 + 8, 8, w / 2 - 16, w - 16);
  const double r_left = GradientEnergy(img.signal(lhalf)) / GradientEnergy(flat(lhalf));
  const double r_right = GradientEnergy(img.signal(rhalf)) / GradientEnergy(flat(rhalf));
  EXPECT_EQ(left > right, r_left < r_right) << r_left << " " << r_right;
}

// ------------------------------------------------------------ geometry

TEST(SimGeometry, PixelSizeFollowsKTimesMagnification) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  for (double m : {300.0, 1000.0, 5000.0}) {
    for (int w : {256, 1024}) {
      ColumnState col = sc.column;
      col.magnification = m;
      col.width = w;
      col.height = 64;
      const double p = 0.00897 * m * w / 1024.0;
      EXPECT_NEAR(col.PixelsPerUm(), p, 1e-12);
      EXPECT_NEAR(scope.PixelsPerUm(col), p, 1e-12);
      EXPECT_NEAR(scope.RenderNoiseFree(AtZ(0), col).frame.pixel_size_um, 1.0 / p, 1e-12);
    }
  }
}

// Image shift b relative to a: phase correlation, refined by a brute-force
// sub-pixel SSD search (phase correlation alone is biased by ~0.05 px).
cv::Point2d Shift(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat wnd;
  cv::createHanningWindow(wnd, a.size(), CV_32F);
  cv::Point2d d = cv::phaseCorrelate(a, b, wnd);
  const cv::Rect roi(32, 32, a.cols - 64, a.rows - 64);
  auto ssd = [&](double dx, double dy) {
    cv::Mat w;
    const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
    cv::warpAffine(a, w, m, a.size(), cv::INTER_CUBIC);
    return cv::norm(w(roi), b(roi), cv::NORM_L2SQR);
  };
  for (int pass = 0; pass < 4; ++pass) {
    const double range = pass < 2 ? 1.0 : 0.06, step = pass < 2 ? 0.05 : 0.0025;
    for (double* c : {&d.x, &d.y}) {
      const double c0 = *c;
      double best = c0, best_e = 1e300;
      for (double t = c0 - range; t <= c0 + range + 1e-9; t += step) {
        *c = t;
        const double e = ssd(d.x, d.y);
        if (e < best_e) best_e = e, best = t;
      }
      *c = best;
    }
  }
  return d;
}

TEST(SimGeometry, StageTranslationMovesTheImageByPTimesDistance) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  for (double m : {500.0, 1000.0, 2000.0}) {
    ColumnState col = sc.column;
    col.magnification = m;
    const double p = scope.PixelsPerUm(col);
    const cv::Mat ref = scope.RenderNoiseFree(AtZ(0), col).signal;
    // A move of a whole number of predicted pixels gives the same image,
    // shifted: b(u + 24, v - 12) = a(u, v) (X_c = x_F, Y_c = -y_F, u = u0 + p X_c).
    Pose6 moved = AtZ(0);
    moved.x_um = 24 / p;
    moved.y_um = 12 / p;
    const cv::Mat b = scope.RenderNoiseFree(moved, col).signal;
    const cv::Rect ra(0, 12, col.width - 24, col.height - 12), rb(24, 0, col.width - 24, col.height - 12);
    EXPECT_LT(cv::norm(ref(ra), b(rb), cv::NORM_INF), 0.05) << "M=" << m;
    // A nearby whole-pixel shift does not match: the test can fail.
    const cv::Rect rb1(23, 0, col.width - 24, col.height - 12);
    EXPECT_GT(cv::norm(ref(ra), b(rb1), cv::NORM_INF), 5.0) << "M=" << m;
  }
  // Sub-pixel: 7 um, 4 um at 500x (7.85, -4.49 px) measured by phase
  // correlation + SSD refinement on the well-sampled image.
  ColumnState col = sc.column;
  col.magnification = 500;
  const double p = scope.PixelsPerUm(col);
  Pose6 moved = AtZ(0);
  moved.x_um = 7.0;
  moved.y_um = 4.0;
  const cv::Point2d d = Shift(scope.RenderNoiseFree(AtZ(0), col).signal, scope.RenderNoiseFree(moved, col).signal);
  EXPECT_NEAR(d.x, p * 7.0, 0.05);
  EXPECT_NEAR(d.y, -p * 4.0, 0.05);
}

// Brute-force scale between two renders (about the image centre): the s that
// best maps `ref` onto `img` in a central window.
double FitScale(const cv::Mat& ref, const cv::Mat& img, double lo, double hi, double step) {
  const cv::Point2f c(0.5f * (ref.cols - 1), 0.5f * (ref.rows - 1));
  const cv::Rect roi(ref.cols / 4, ref.rows / 4, ref.cols / 2, ref.rows / 2);
  double best_s = 1, best_e = 1e300;
  for (double s = lo; s <= hi + 1e-12; s += step) {
    cv::Mat warped;
    cv::warpAffine(ref, warped, cv::getRotationMatrix2D(c, 0, s), ref.size(), cv::INTER_LINEAR);
    const double e = cv::norm(warped(roi), img(roi), cv::NORM_L2SQR);
    if (e < best_e) best_e = e, best_s = s;
  }
  return best_s;
}

TEST(SimGeometry, ZMoveKeepsScaleInParallelAndChangesItInPerspective) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  const double dz_um = 500;  // towards the column
  for (Projection proj : {Projection::kParallel, Projection::kPerspective}) {
    ColumnState col = sc.column;
    col.projection = proj;
    const cv::Mat ref = scope.RenderNoiseFree(AtZ(0), col).signal;
    col.working_distance_mm = scope.InFocusWorkingDistanceMm(AtZ(dz_um));  // refocus: same blur
    const cv::Mat near = scope.RenderNoiseFree(AtZ(dz_um), col).signal;
    const double s = FitScale(ref, near, 0.97, 1.08, 0.001);
    if (proj == Projection::kParallel) {
      EXPECT_NEAR(s, 1.0, 0.0015) << "parallel: no scale change with Z";
    } else {
      EXPECT_NEAR(s, 10000.0 / (10000.0 - dz_um), 0.002) << "perspective: scale W0 / Z_c";
    }
  }
}

TEST(SimGeometry, RotationAboutZRotatesTheImageAboutThePivot) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  const cv::Mat ref = scope.RenderNoiseFree(AtZ(0), sc.column).signal;
  Pose6 rotated = AtZ(0);
  rotated.rz_rad = 3 * kDegToRad;
  const cv::Mat img = scope.RenderNoiseFree(rotated, sc.column).signal;
  const cv::Point2f c(0.5f * (ref.cols - 1), 0.5f * (ref.rows - 1));
  const cv::Rect roi(64, 64, 128, 128);
  double best = 0, best_e = 1e300;
  for (double a = -4; a <= 4.0001; a += 0.05) {
    cv::Mat w;
    cv::warpAffine(ref, w, cv::getRotationMatrix2D(c, a, 1.0), ref.size());
    const double e = cv::norm(w(roi), img(roi), cv::NORM_L2SQR);
    if (e < best_e) best_e = e, best = a;
  }
  // Y_c = -y_F flips the handedness: +rz on the stage is -rz in the image;
  // getRotationMatrix2D's positive angle is counter-clockwise on screen.
  EXPECT_NEAR(best, 3.0, 0.06);
}

// ------------------------------------------------------------ noise

TEST(SimNoise, VarianceScalesInverselyWithDwellTime) {
  Scenario sc;
  sc.sample = MakeUniform("textureless", 2000, 0.5f);
  sc.column.width = sc.column.height = 256;
  sc.camera_T_stage = DefaultCameraTStage(sc.physics.nominal_wd_mm);
  const Microscope scope(sc);
  const PhysicsOptions& ph = sc.physics;
  for (double dwell : {0.1, 0.4, 1.6, 6.4}) {
    ColumnState col = sc.column;
    col.dwell_time_us = dwell;
    const cv::Mat img = scope.Render(AtZ(0), col, 5).frame.image;
    cv::Scalar mean, sd;
    cv::meanStdDev(img, mean, sd);
    // Model: grey = 255 c n/N + detector, n ~ Poisson(N s), N = e I dwell.
    const double n_full = ph.electrons_per_pa_us * col.probe_current_pa * dwell;
    const double shot = 255.0 * ph.contrast * std::sqrt(0.5 / n_full);
    const double predicted = shot * shot + ph.detector_noise * ph.detector_noise + 1.0 / 12.0;
    EXPECT_NEAR(mean[0], 127.5, 0.5) << "dwell " << dwell;
    EXPECT_NEAR(sd[0] * sd[0], predicted, 0.05 * predicted) << "dwell " << dwell;
  }
}

TEST(SimNoise, PureShotNoiseIsPoissonAtLowCounts) {
  Scenario sc;
  sc.sample = MakeUniform("textureless", 2000, 0.5f);
  sc.column.width = sc.column.height = 256;
  sc.physics.detector_noise = 0;
  sc.physics.electrons_per_pa_us = 0.08;  // N = 8 counts full scale -> mean 4 counts
  sc.camera_T_stage = DefaultCameraTStage(sc.physics.nominal_wd_mm);
  const Microscope scope(sc);
  const cv::Mat img = scope.Render(AtZ(0), sc.column, 9).frame.image;
  // Grey = 255 n / 8: integer counts; P(n = 0) = exp(-4).
  const double zero_fraction = cv::countNonZero(img == 0) / static_cast<double>(img.total());
  EXPECT_NEAR(zero_fraction, std::exp(-4.0), 0.004);
  cv::Scalar mean, sd;
  cv::meanStdDev(img, mean, sd);
  EXPECT_NEAR(mean[0], 255.0 * 4 / 8, 1.0);
}

TEST(SimNoise, LineCorrelationCorrelatesNeighboursAlongTheScanLine) {
  Scenario sc;
  sc.sample = MakeUniform("textureless", 2000, 0.5f);
  sc.column.width = sc.column.height = 256;
  sc.physics.line_correlation = 0.6;
  sc.column.dwell_time_us = 0.2;
  sc.camera_T_stage = DefaultCameraTStage(sc.physics.nominal_wd_mm);
  const Microscope scope(sc);
  cv::Mat img;
  scope.Render(AtZ(0), sc.column, 3).frame.image.convertTo(img, CV_64F);
  img -= cv::mean(img)[0];
  auto corr = [&](int dx, int dy) {
    const cv::Mat a = img(cv::Rect(0, 0, img.cols - dx, img.rows - dy));
    const cv::Mat b = img(cv::Rect(dx, dy, img.cols - dx, img.rows - dy));
    return a.dot(b) / std::sqrt(a.dot(a) * b.dot(b));
  };
  EXPECT_NEAR(corr(1, 0), 0.6, 0.05) << "horizontal AR(1)";
  EXPECT_NEAR(corr(0, 1), 0.0, 0.03) << "lines are independent";
}

// ------------------------------------------------------------ effects and inputs

TEST(SimEffects, DriftMovesTheImageOverTimeOnlyWhenOn) {
  Scenario sc = FlatScenario();
  sc.physics.detector_noise = 0;
  sc.physics.electrons_per_pa_us = 1e6;  // nearly noise-free
  sc.physics.drift_rate_x_um_per_s = 0.02;
  sc.physics.drift_walk_um = 0;
  cv::Mat a, b;
  Microscope(sc).Render(AtZ(0), sc.column, 1, 0).frame.image.convertTo(a, CV_32F);
  Microscope(sc).Render(AtZ(0), sc.column, 1, 100).frame.image.convertTo(b, CV_32F);
  EXPECT_NEAR(Shift(a, b).x, 0.0, 0.05) << "drift is off by default";
  sc.physics.drift = true;
  const Microscope scope(sc);
  scope.Render(AtZ(0), sc.column, 1, 100).frame.image.convertTo(b, CV_32F);
  EXPECT_NEAR(Shift(a, b).x, 0.02 * 100 * scope.PixelsPerUm(sc.column), 0.1);
}

TEST(SimEffects, BrightnessStepsChangeTheMeanGreyLevel) {
  Scenario sc = FlatScenario();
  sc.physics.brightness_steps = true;
  sc.physics.step_interval_s = 10;
  const Microscope scope(sc);
  const double m0 = cv::mean(scope.Render(AtZ(0), sc.column, 1, 5).frame.image)[0];
  const double m0b = cv::mean(scope.Render(AtZ(0), sc.column, 2, 9).frame.image)[0];
  const double m1 = cv::mean(scope.Render(AtZ(0), sc.column, 1, 45).frame.image)[0];
  EXPECT_NEAR(m0, m0b, 0.3) << "no step between t = 5 s and 9 s";
  EXPECT_GT(std::abs(m1 - m0), 2.0) << "steps at 10, 20, 30, 40 s";
}

TEST(SimEffects, WorkingDistanceRotatesAndScalesOnlyWhenOn) {
  Scenario sc = FlatScenario();
  sc.physics.wd_rotation_scale = true;
  sc.physics.wd_scale_per_mm = 0.01;
  sc.physics.wd_rotation_rad_per_mm = 0;
  const Microscope scope(sc);
  ColumnState col = sc.column;
  const cv::Mat ref = scope.RenderNoiseFree(AtZ(0), col).signal;
  col.working_distance_mm = 12;                       // +2 mm: 2 % larger image
  const cv::Mat img = scope.RenderNoiseFree(AtZ(-2000), col).signal;  // refocused
  EXPECT_NEAR(FitScale(ref, img, 0.99, 1.04, 0.001), 1.02, 0.0015);
}

TEST(SimEffects, LensHysteresisLagsInTheDirectionOfTheLastMove) {
  LensHysteresisState s;
  s = StepLensHysteresis(10.0, 4.0, s);
  EXPECT_DOUBLE_EQ(s.effective_wd_mm, 10.0);
  s = StepLensHysteresis(10.1, 4.0, s);  // moving up: lags 2 um below
  EXPECT_NEAR(s.effective_wd_mm, 10.098, 1e-12);
  s = StepLensHysteresis(10.05, 4.0, s);  // reversing: lags 2 um above
  EXPECT_NEAR(s.effective_wd_mm, 10.052, 1e-12);
}

TEST(SimInputs, InvalidColumnIsRefusedWithAReason) {
  const Scenario sc = FlatScenario();
  const Microscope scope(sc);
  ColumnState col = sc.column;
  col.dwell_time_us = -1;
  std::string why;
  EXPECT_FALSE(col.IsValid(&why));
  EXPECT_NE(why.find("dwell"), std::string::npos);
  EXPECT_THROW(scope.Render(AtZ(0), col, 1), InputError);
  col = sc.column;
  col.width = 0;
  EXPECT_THROW(scope.RenderNoiseFree(AtZ(0), col), InputError);
  Pose6 bad = AtZ(0);
  bad.x_um = std::nan("");
  EXPECT_THROW(scope.RenderNoiseFree(bad, sc.column), InputError);
}

TEST(SimInputs, ScenarioWithTheSampleBehindTheColumnIsRefused) {
  Scenario sc = FlatScenario();
  sc.camera_T_stage = Eigen::Isometry3d::Identity();  // forgot DefaultCameraTStage
  EXPECT_THROW(Microscope{sc}, InputError);
  sc.sample = nullptr;
  EXPECT_THROW(Microscope{sc}, InputError);
}

TEST(SimInputs, UnknownScenarioNamesTheKnownOnes) {
  try {
    LoadScenario("no-such-scenario");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("thesis-sem-1000x"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadScenario("/nonexistent/x.yaml"), InputError);
}

TEST(SimScenarios, AllScenariosLoadAndRender) {
  const std::vector<std::string> names = ListScenarios();
  for (const char* required : {"thesis-sem-1000x", "thesis-sem-noisy", "thesis-optical-60x", "calibration-rig",
                               "textureless", "saturated"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
  }
  for (const std::string& n : names) {
    const Scenario sc = LoadScenario(n);
    ColumnState col = sc.column;
    col.width = col.height = 64;
    const SimImage img = Microscope(sc).Render(sc.goal_pose, col, 1);
    EXPECT_EQ(img.frame.image.type(), CV_8UC1) << n;
  }
}

TEST(SimScenarios, ThesisStartIsBlurredByAbout2Point4Px) {
  const Scenario sc = LoadScenario("thesis-sem-1000x");
  EXPECT_DOUBLE_EQ(sc.start_offset.z_um, 120);
  EXPECT_NEAR(sc.start_offset.rz_rad, -3 * kDegToRad, 1e-12);
  const Pose6 start = Pose6::FromVector(sc.goal_pose.AsVector() + sc.start_offset.AsVector());
  const Microscope scope(sc);
  const SimImage img = scope.RenderNoiseFree(start, sc.column);
  const double centre = img.sigma_px.at<float>(256, 256);
  EXPECT_NEAR(centre, 2.42, 0.25) << "relief and tilt change it a little";
}

TEST(SimScenarios, NegativeScenesHaveNoTextureOrAreSaturated) {
  for (const char* name : {"textureless", "saturated"}) {
    const Scenario sc = LoadScenario(name);
    ColumnState col = sc.column;
    col.width = col.height = 128;
    const SimImage img = Microscope(sc).RenderNoiseFree(sc.goal_pose, col);
    cv::Scalar mean, sd;
    cv::meanStdDev(img.frame.image, mean, sd);
    EXPECT_LT(sd[0], 0.5) << name;
    if (std::string(name) == "saturated") {
      EXPECT_GT(mean[0], 254.99) << name;
    }
  }
}

TEST(SimSamples, ChessboardRigIsExactlyBoxFiltered) {
  RigOptions ro;
  const auto rig = MakeChessboardRig(ro);
  ASSERT_EQ(rig->rig_fields().size(), 5u);
  const RigField* f25 = nullptr;
  for (const RigField& f : rig->rig_fields())
    if (f.square_um == 25) f25 = &f;
  ASSERT_NE(f25, nullptr);
  EXPECT_DOUBLE_EQ(f25->centre_x_um, 0);  // centre_square_um default 25
  const double left = -4.5 * 25, top = -3.5 * 25;
  // Centre of the first square: dark; of the second: light.
  EXPECT_NEAR(rig->Albedo(left + 12.5, top + 12.5, 0.01f), ro.dark_albedo, 1e-6);
  EXPECT_NEAR(rig->Albedo(left + 37.5, top + 12.5, 0.01f), ro.light_albedo, 1e-6);
  // A footprint straddling an inner edge half-and-half averages the two.
  EXPECT_NEAR(rig->Albedo(left + 25, top + 12.5, 2.0f), 0.5 * (ro.dark_albedo + ro.light_albedo), 1e-5);
  // A footprint of two squares averages to the mid grey.
  EXPECT_NEAR(rig->Albedo(left + 50, top + 50, 50.0f), 0.5 * (ro.dark_albedo + ro.light_albedo), 1e-5);
}

}  // namespace
}  // namespace semvs::sim

#include "semvs/imaging/column_control.h"

namespace semvs::sim {
namespace {

TEST(ColumnControl, ValidSettingIsApplied) {
  const ColumnState s;
  const Result<ColumnState> r = ApplyColumnSetting(s, ColumnSetting::kWorkingDistance, 9.5);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_DOUBLE_EQ(r->working_distance_mm, 9.5);
  EXPECT_DOUBLE_EQ(r->magnification, s.magnification);
}

TEST(ColumnControl, OutOfRangeIsRefusedWithTheReason) {
  const ColumnState s;
  for (auto [setting, value] : std::vector<std::pair<ColumnSetting, double>>{
           {ColumnSetting::kWorkingDistance, 0.1}, {ColumnSetting::kWorkingDistance, 1e9},
           {ColumnSetting::kMagnification, -5}, {ColumnSetting::kDwellTime, 0},
           {ColumnSetting::kAveraging, 2.5}, {ColumnSetting::kAveraging, 0},
           {ColumnSetting::kMagnification, std::nan("")}}) {
    const Result<ColumnState> r = ApplyColumnSetting(s, setting, value);
    ASSERT_FALSE(r.ok()) << ToString(setting) << " " << value;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(r.status().message().find(ToString(setting)), std::string::npos) << r.status().message();
  }
}

}  // namespace
}  // namespace semvs::sim

#include <filesystem>

namespace semvs::sim {
namespace {

TEST(SimSamples, ImageFileGetsItsPhysicalSize) {
  const std::string path = "/usr/share/doc/opencv-doc/examples/data/baboon.jpg";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "opencv-doc images not installed";
  const auto s = MakeFromImageFile(path, 200.0);
  EXPECT_DOUBLE_EQ(s->size_x_um(), 200.0);
  EXPECT_NEAR(s->texel_um(), 200.0 / 512, 1e-12);  // baboon.jpg is 512 x 512
  EXPECT_TRUE(s->flat());
  // Texture in [0, 1], background outside the image.
  const float a = s->Albedo(0, 0, 0.1f);
  EXPECT_GE(a, 0.0f);
  EXPECT_LE(a, 1.0f);
  EXPECT_FLOAT_EQ(s->Albedo(500, 500, 0.1f), 0.2f);
}

TEST(SimSamples, MissingImageFileIsAnInputError) {
  EXPECT_THROW(MakeFromImageFile("/nonexistent/file.png", 100), InputError);
  EXPECT_THROW(MakeFromImageFile("/usr/share/doc/opencv-doc/examples/data/baboon.jpg", -1), InputError);
}

TEST(SimSamples, UnknownSampleKindOrKeyIsRefused) {
  EXPECT_THROW(MakeSampleFromYaml(YAML::Load("{kind: plasma}")), InputError);
  EXPECT_THROW(MakeSampleFromYaml(YAML::Load("{kind: [membrane]}")), InputError);  // found by fuzzing
  EXPECT_THROW(MakeSampleFromYaml(YAML::Load("{kind: {a: 1}}")), InputError);
  EXPECT_THROW(MakeSampleFromYaml(YAML::Load("{kind: membrane, sizee_um: 10}")), InputError);
  EXPECT_THROW(MakeSampleFromYaml(YAML::Load("{kind: membrane, size_um: -10}")), InputError);
}

}  // namespace
}  // namespace semvs::sim
