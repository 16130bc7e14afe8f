// The optics learner on simulator sweeps (issue 15, item 2): the stage moves
// the goal view in z, the slope σ/µm, z0 and the aperture are learned from the
// frames alone; the scenario's aperture is read only to score the result.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "semvs/dfd/optics.h"
#include "semvs/imaging/sim.h"

namespace semvs::dfd {
namespace {

struct Learned {
  LearnedOptics optics;
  double true_aperture_um = 0, true_dof_um = 0;
};

// A sweep of ±span_dof depths of field in steps of D/4 around focus (the span
// is chosen from the nominal magnification only: D is not known to the learner).
Learned LearnAt(const std::string& scenario, double magnification, double z_offset_um, double span_um, int n = 33) {
  sim::Scenario sc = sim::LoadScenario(scenario);
  sc.column.magnification = magnification;
  const sim::Microscope scope(sc);
  std::vector<SweepImage> sweep;
  for (int i = 0; i < n; ++i) {
    const double z = -span_um + 2 * span_um * i / (n - 1);
    Pose6 pose = sc.goal_pose;
    pose.z_um += z_offset_um + z;
    sweep.push_back({z, scope.Render(pose, sc.column, 900 + i).frame.image});
  }
  const double pixel_um = 1.0 / scope.PixelsPerUm(sc.column);
  auto o = LearnOpticsFromSweep(sweep, sc.column.working_distance_mm, pixel_um);
  EXPECT_TRUE(o.ok()) << o.status().ToString();
  Learned l;
  if (o.ok()) l.optics = *o;
  l.true_aperture_um = sc.physics.aperture_radius_um;
  l.true_dof_um = scope.DepthOfFieldUm(sc.column);
  std::printf("optics %s %5.0fx: aperture %.2f +- %.2f um (true %.1f, error %.2f %%), D %.1f um (true %.1f), "
              "z0 %.1f +- %.1f um, G-peak offset %.1f +- %.1f um, %d samples\n",
              scenario.c_str(), magnification, l.optics.aperture_radius_um, l.optics.aperture_radius_std_um, l.true_aperture_um,
              100 * (l.optics.aperture_radius_um / l.true_aperture_um - 1), l.optics.depth_of_field_um,
              l.true_dof_um, l.optics.focus_z_um, l.optics.focus_z_std_um, l.optics.g_peak_offset_um,
              l.optics.g_peak_offset_std_um, l.optics.samples_used);
  return l;
}

// The calibration rig (chessboard, as a lab calibrates on a target), at the two
// ends of its magnification range in the autofocus benchmark.
TEST(OpticsSim, RecoversApertureAt1200x) {
  // Focus 40 µm above the sweep's start: z0 must come out near +40.
  const Learned l = LearnAt("calibration-rig", 1200, -40, 150);
  EXPECT_NEAR(l.optics.aperture_radius_um, l.true_aperture_um, 0.05 * l.true_aperture_um);
  EXPECT_NEAR(l.optics.depth_of_field_um, l.true_dof_um, 0.05 * l.true_dof_um);
  EXPECT_NEAR(l.optics.focus_z_um, 40, 0.25 * l.true_dof_um);
  EXPECT_EQ(l.optics.SideOf(0), DefocusSide::kBelowFocus);
  EXPECT_GT(l.optics.aperture_radius_std_um, 0);
  EXPECT_LT(l.optics.aperture_radius_std_um, 0.05 * l.true_aperture_um);
}

TEST(OpticsSim, RecoversApertureAt600x) {
  // Focus 60 µm below the start: the other side.
  const Learned l = LearnAt("calibration-rig", 600, 60, 300);
  EXPECT_NEAR(l.optics.aperture_radius_um, l.true_aperture_um, 0.05 * l.true_aperture_um);
  EXPECT_NEAR(l.optics.depth_of_field_um, l.true_dof_um, 0.05 * l.true_dof_um);
  EXPECT_NEAR(l.optics.focus_z_um, -60, 0.25 * l.true_dof_um);
  EXPECT_EQ(l.optics.SideOf(0), DefocusSide::kAboveFocus);
}

// The relief sample (membrane, thesis-sem-1000x) with the supervisor's teach
// sweep (±150 µm, 41 frames): 1–2 % of its pixels saturate on bright wrinkle
// edges, which read the aperture 81 µm (−10 %) before clipped pixels were
// left out of the blur match.
TEST(OpticsSim, RecoversApertureOnTheReliefAt1000x) {
  const Learned l = LearnAt("thesis-sem-1000x", 1000, 0, 150, 41);
  EXPECT_NEAR(l.optics.aperture_radius_um, l.true_aperture_um, 0.05 * l.true_aperture_um);
  EXPECT_NEAR(l.optics.depth_of_field_um, l.true_dof_um, 0.05 * l.true_dof_um);
  EXPECT_NEAR(l.optics.focus_z_um, 0, 0.25 * l.true_dof_um);
}

// The same sample at 500x: the second magnification on the relief.
TEST(OpticsSim, RecoversApertureOnTheReliefAt500x) {
  const Learned l = LearnAt("thesis-sem-1000x", 500, -40, 200, 33);
  EXPECT_NEAR(l.optics.aperture_radius_um, l.true_aperture_um, 0.05 * l.true_aperture_um);
  EXPECT_NEAR(l.optics.focus_z_um, 40, 0.25 * l.true_dof_um);
}

// Blur matching with clipped bright features: a random texture with spikes
// well above full scale, blurred by a known s, both frames clipped to 8 bits.
TEST(OpticsMatch, ClippedPixelsDoNotBiasTheBlur) {
  cv::Mat sharp(256, 256, CV_32F);
  cv::RNG rng(5);
  rng.fill(sharp, cv::RNG::UNIFORM, 40, 160);
  cv::GaussianBlur(sharp, sharp, cv::Size(0, 0), 0.8);
  for (int i = 0; i < 60; ++i) {  // bright edges up to three times full scale
    const int x = rng.uniform(0, 250), y = rng.uniform(0, 256);
    sharp(cv::Rect(x, y, 6, 1)) += 600;
  }
  for (double s : {1.5, 2.5, 3.5}) {
    cv::Mat blurred;
    cv::GaussianBlur(sharp, blurred, cv::Size(0, 0), s);
    cv::Mat ref8, cur8;
    sharp.convertTo(ref8, CV_8U);
    blurred.convertTo(cur8, CV_8U);
    ASSERT_GT(cv::countNonZero(ref8 == 255), 200);  // the reference is clipped
    auto m = MatchBlurSigmaPx(ref8, cur8, 6);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_NEAR(*m, s, 0.03 * s) << "true blur " << s;
  }
  // A reference clipped nearly everywhere leaves nothing to match: refused.
  cv::Mat white(256, 256, CV_8U, cv::Scalar(255));
  white(cv::Rect(0, 0, 256, 4)).setTo(100);
  auto r = MatchBlurSigmaPx(white, white, 6);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
}

// Sweep frames of a scenario at its magnification, ±span µm about focus.
std::vector<SweepImage> SweepOf(const std::string& scenario, double span_um, int n) {
  sim::Scenario sc = sim::LoadScenario(scenario);
  const sim::Microscope scope(sc);
  std::vector<SweepImage> sweep;
  for (int i = 0; i < n; ++i) {
    const double z = -span_um + 2 * span_um * i / (n - 1);
    Pose6 pose = sc.goal_pose;
    pose.z_um += z;
    sweep.push_back({z, scope.Render(pose, sc.column, 700 + i).frame.image});
  }
  return sweep;
}

// The low-texture membrane (issue 16): its sharpest frame is below the
// single-frame texture test (G/px 1.6x white noise's) but its G curve has a
// peak, so the optics are learned; a texture-less sample's curve is flat
// (noise only) and the sweep is refused with the reason.
TEST(OpticsSim, LearnsOnALowTextureMembraneAndRefusesATextureLessSample) {
  const sim::Scenario low = sim::LoadScenario("robust-low-texture");
  const sim::Microscope scope(low);
  auto o = LearnOpticsFromSweep(SweepOf("robust-low-texture", 150, 31), low.column.working_distance_mm,
                                1.0 / scope.PixelsPerUm(low.column));
  ASSERT_TRUE(o.ok()) << o.status().ToString();
  EXPECT_NEAR(o->aperture_radius_um / low.physics.aperture_radius_um, 1.0, 0.1);

  const sim::Scenario flat = sim::LoadScenario("textureless");
  const sim::Microscope flat_scope(flat);
  auto r = LearnOpticsFromSweep(SweepOf("textureless", 150, 31), flat.column.working_distance_mm,
                                1.0 / flat_scope.PixelsPerUm(flat.column));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
  EXPECT_NE(r.status().message().find("no focus information"), std::string::npos) << r.status().message();
}

TEST(OpticsSim, RefusesASweepThatDoesNotCrossFocus) {
  // Too few frames to fit: refused with a reason, not a made-up aperture.
  std::vector<OpticsSample> s = {{0, 1, true, 0.1}, {1, 2, true, 0.2}, {2, 3, true, 0.3}};
  auto o = LearnOptics(s, 10, 0.2);
  ASSERT_FALSE(o.ok());
  EXPECT_EQ(o.status().code(), StatusCode::kRefused);
  // Linear σ² (no curvature): refused.
  s.clear();
  for (int i = 0; i < 10; ++i) s.push_back({double(i), double(i), true, 0.5 * i});
  o = LearnOptics(s, 10, 0.2);
  ASSERT_FALSE(o.ok());
  EXPECT_FALSE(LearnOptics(s, 0, 0.2).ok());  // no working distance
}

}  // namespace
}  // namespace semvs::dfd
