// L_G against finite differences of G on noise-free simulator renders moved
// in z (PHYSICS.md "Tests that tie algorithm to physics"), and the estimator
// on simulated frames.
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "semvs/dfd/estimator.h"
#include "semvs/dfd/gradient.h"
#include "semvs/imaging/sim.h"

namespace semvs::dfd {
namespace {

class SimJacobian : public ::testing::Test {
 protected:
  void SetUp() override {
    scenario_ = sim::LoadScenario("thesis-sem-1000x");
    scope_.emplace(scenario_);
    column_ = scenario_.column;
  }
  // Noise-free float signal (no 8-bit quantisation) at stage z offset dz from the goal.
  cv::Mat SignalAt(double dz_um) const {
    Pose6 pose = scenario_.goal_pose;
    pose.z_um += dz_um;
    return scope_->RenderNoiseFree(pose, column_).signal;
  }
  // G of the noise-free render at dz (cached: renders dominate the test time).
  double G(double dz_um) const {
    static std::map<double, double> cache;
    if (auto it = cache.find(dz_um); it != cache.end()) return it->second;
    GradientOptions o;
    o.refuse_textureless = false;
    return cache[dz_um] = ComputeGradientFeature(SignalAt(dz_um), {}, o)->g;
  }
  BlurModel Optics() const {
    return BlurModel::FromOptics(scenario_.physics.aperture_radius_um, column_.working_distance_mm,
                                 column_.PixelsPerUm(), scenario_.physics.probe_size_um, 0.0);
  }
  sim::Scenario scenario_;
  std::optional<sim::Microscope> scope_;
  sim::ColumnState column_;
};

TEST_F(SimJacobian, AnalyticJacobianMatchesFiniteDifferences) {
  GradientOptions o;
  o.refuse_textureless = false;
  for (double z : {-150.0, -90.0, 80.0, 140.0}) {
    const double h = 3.0;
    const double fd = (G(z + h) - G(z - h)) / (2 * h);
    auto f = ComputeGradientFeature(SignalAt(z), {}, o);
    ASSERT_TRUE(f.ok());
    const double lg = AnalyticJacobian(*f, Optics(), z);
    EXPECT_GT(std::abs(fd), 0);
    EXPECT_EQ(std::signbit(lg), std::signbit(fd)) << "z " << z;
    EXPECT_NEAR(lg / fd, 1.0, 0.15) << "z " << z << " analytic " << lg << " fd " << fd;
  }
}

TEST_F(SimJacobian, RationalJacobianMatchesFiniteDifferences) {
  // Training data on the reduced range of §4.2.4.2 (one side of focus).
  std::vector<ZGSample> history;
  for (double z = -200; z <= -30; z += 17) history.push_back({z, G(z)});
  for (auto form : {RationalForm::kInverseQuadratic, RationalForm::kQuadraticOverQuadratic}) {
    RationalFitOptions ro;
    ro.form = form;
    for (double z : {-165.0, -115.0, -75.0}) {
      const double h = 3.0;
      const double fd = (G(z + h) - G(z - h)) / (2 * h);
      auto lg = RationalJacobian(history, z, ro);
      ASSERT_TRUE(lg.ok()) << lg.status().ToString();
      EXPECT_NEAR(*lg / fd, 1.0, form == RationalForm::kInverseQuadratic ? 0.25 : 0.15)
          << "form " << static_cast<int>(form) << " z " << z;
    }
  }
}

TEST_F(SimJacobian, EstimatorOnSimulatedFrames) {
  EstimatorOptions eo;
  eo.side = DefocusSide::kBelowFocus;
  Pose6 goal = scenario_.goal_pose;
  const Frame ref = scope_->Render(goal, column_, 11).frame;
  auto st = SetReference(ref, EstimatorState{}, eo);
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  Pose6 pose = goal;
  pose.z_um -= 100;
  Frame frame = scope_->Render(pose, column_, 12).frame;
  frame.seq = 77;
  const EstimatorOutput out = EstimateFrame(frame, *st, eo);
  ASSERT_TRUE(out.status.ok()) << out.status.ToString();
  EXPECT_EQ(out.estimate.frame_seq, 77u);
  ASSERT_TRUE(out.estimate.blur.has_value());
  EXPECT_NEAR(out.estimate.blur->sigma_px, Optics().SigmaPx(-100), 0.5);
  EXPECT_TRUE(out.estimate.jacobian_valid);
  EXPECT_GT(out.estimate.dg_dz_per_um, 0);  // below focus, G rises with z
  EXPECT_GT(out.estimate.noise_level, 1.0);
}

TEST_F(SimJacobian, TextureLessScenarioIsRefused) {
  const sim::Scenario flat = sim::LoadScenario("textureless");
  const sim::Microscope scope(flat);
  const Frame frame = scope.Render(flat.goal_pose, flat.column, 3).frame;
  const EstimatorOutput out = EstimateFrame(frame, EstimatorState{}, EstimatorOptions{});
  EXPECT_EQ(out.status.code(), StatusCode::kRefused);
  EXPECT_EQ(out.status.message().rfind("no focus information", 0), 0u) << out.status.message();
}

}  // namespace
}  // namespace semvs::dfd
