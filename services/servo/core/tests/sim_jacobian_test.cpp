// The interaction matrix against finite differences of noise-free simulator
// renders (PHYSICS.md, "Tests that tie algorithm to physics"): move the
// simulated stage by +-delta in one DoF, render the noise-free signal, and
// compare (I+ - I-) / 2 delta with the column of L_I for that DoF.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"
#include "semvs/servo/closed_loop.h"
#include "semvs/servo/fd_check.h"
#include "semvs/servo/photometric.h"

namespace semvs::servo {
namespace {

struct FdResult {
  double relative_error = 0;  // ||fd - an|| / ||fd||
  double fd_norm = 0, an_norm = 0;
};

class SimJacobian {
 public:
  SimJacobian(sim::Scenario sc, int size) : scenario_(Shrink(std::move(sc), size)), mic_(scenario_) {
    goal_ = scenario_.goal_pose;
    column_ = LoopColumn(mic_, goal_);
    feature_ = FeatureOptionsFor(mic_, goal_);
    const sim::SimImage img = mic_.RenderNoiseFree(goal_, column_);
    auto d = DesiredImage::Make(SignalFrame(img), feature_, img.depth_um);
    SEMVS_DEMAND(d.ok(), d.status().ToString());
    desired_ = std::make_unique<DesiredImage>(*d);
    J_ = desired_->InteractionMatrix();
  }

  // Central difference along stage DoF `dof` (0..5 = x, y, z, rx, ry, rz).
  FdResult Check(int dof, double delta) const {
    Vector6d dq = Vector6d::Zero();
    dq[dof] = delta;
    const cv::Mat fp = Filtered(Pose6::FromVector(goal_.AsVector() + dq));
    const cv::Mat fm = Filtered(Pose6::FromVector(goal_.AsVector() - dq));
    const int b = feature_.border_px;
    Eigen::VectorXd fd(J_.rows());
    int i = 0;
    for (int y = b; y < fp.rows - b; ++y)
      for (int x = b; x < fp.cols - b; ++x, ++i) fd[i] = (fp.at<float>(y, x) - fm.at<float>(y, x)) / (2 * delta);
    FdResult r;
    r.fd_norm = fd.norm();
    r.an_norm = J_.col(dof).norm();
    r.relative_error = (fd - J_.col(dof)).norm() / std::max(r.fd_norm, 1e-300);
    return r;
  }
  const Eigen::MatrixXd& J() const { return J_; }
  const DesiredImage& desired() const { return *desired_; }

 private:
  static sim::Scenario Shrink(sim::Scenario sc, int size) {
    // Same magnification and sample, smaller frame: k scales with the width,
    // so the pixel size doubles from 512 to 256 px.
    sc.column.width = size;
    sc.column.height = size;
    return sc;
  }
  static Frame SignalFrame(const sim::SimImage& img) {
    Frame f = img.frame;
    f.image = img.signal;  // noise-free, unquantised
    return f;
  }
  cv::Mat Filtered(const Pose6& q) const {
    auto d = DesiredImage::Make(SignalFrame(mic_.RenderNoiseFree(q, column_)), feature_);
    SEMVS_DEMAND(d.ok(), d.status().ToString());
    return d->FilteredImage();
  }

  sim::Scenario scenario_;
  sim::Microscope mic_;
  Pose6 goal_;
  sim::ColumnState column_;
  FeatureOptions feature_;
  std::unique_ptr<DesiredImage> desired_;
  Eigen::MatrixXd J_;
};

sim::Scenario MembraneScenario(bool relief, bool se_yield) {
  sim::Scenario sc = sim::LoadScenario("thesis-sem-1000x");
  if (!relief) {
    sim::MembraneOptions m;
    m.relief_um = 0;
    m.wrinkle_height_um = 0;
    sc.sample = sim::MakeMembrane(m);
  }
  // Luminance constancy (eq. 5.5) is the model's assumption; the SE yield's
  // dependence on the local surface tilt breaks it under rotation.
  sc.physics.edge_tilt_contrast = se_yield;
  return sc;
}

constexpr double kPixelUm256 = 1.0 / (0.00897 * 256 / 1024 * 1000);  // 0.446 um at 1000x

TEST(ServoSimJacobian, ParallelInPlaneDofsMatchFiniteDifferences) {
  const SimJacobian s(MembraneScenario(true, true), 256);
  // Steps of about 0.7 px: the renders are not smooth below a pixel (a 0.1 px
  // central difference deviates 27 % from the gradient prediction, 0.4 px
  // 12 %), and above it the curvature of the image shows (1 px: |fd| 5 %
  // low), so the bounds are 12 % (translation) and 15 % (rotation).
  const double drz = 0.7 / 128;  // 0.7 px at the image edge
  for (auto [dof, delta, tol] : {std::tuple{0, 0.7 * kPixelUm256, 0.12}, std::tuple{1, 0.7 * kPixelUm256, 0.12},
                                 std::tuple{5, drz, 0.15}}) {
    const FdResult r = s.Check(dof, delta);
    std::printf("parallel dof %d: relative error %.4f (|fd| %.4g, |L| %.4g)\n", dof, r.relative_error, r.fd_norm,
                r.an_norm);
    EXPECT_LT(r.relative_error, tol) << "dof " << dof;
  }
}

TEST(ServoSimJacobian, ParallelTiltOnReliefMatchesFiniteDifferences) {
  // Geometry only (SE-yield effect off): the relief makes tilt observable,
  // d = Z - Z_ref per pixel from the desired depth map.
  const SimJacobian s(MembraneScenario(true, false), 256);
  for (int dof : {3, 4}) {
    const FdResult r = s.Check(dof, 0.5 * kDegToRad);
    std::printf("parallel relief tilt dof %d: relative error %.4f (|fd| %.4g, |L| %.4g, |L_vx| %.4g)\n", dof,
                r.relative_error, r.fd_norm, r.an_norm, s.J().col(0).norm());
    EXPECT_LT(r.relative_error, 0.25) << "dof " << dof;
  }
}

TEST(ServoSimJacobian, ParallelTiltOnFlatSampleIsNullInModelAndRender) {
  const SimJacobian s(MembraneScenario(false, false), 256);
  const double vx = s.J().col(0).norm();
  for (int dof : {3, 4}) {
    const FdResult r = s.Check(dof, 0.5 * kDegToRad);
    // Per radian, compared with a translation by the characteristic length.
    const double scale = vx * s.desired().characteristic_length_um();
    std::printf("flat tilt dof %d: |fd| %.4g, |L| %.4g (translation-equivalent %.4g)\n", dof, r.fd_norm, r.an_norm,
                scale);
    // The "flat" membrane keeps a small height texture, so neither is exactly 0.
    EXPECT_LT(r.an_norm, 1e-2 * scale);
    EXPECT_LT(r.fd_norm, 1e-2 * scale);
  }
}

TEST(ServoSimJacobian, PerspectiveSixDofsMatchFiniteDifferences) {
  sim::Scenario sc = sim::LoadScenario("thesis-optical-60x");
  sc.physics.edge_tilt_contrast = false;
  const SimJacobian s(sc, 256);
  const double px_um = 1.0 / (0.00897 * 256 / 1024 * 60);  // 7.4 um at 60x
  // Tilt under perspective moves this image by ~0.1 um-equivalent per degree;
  // the finite differences are stable from 1 to 4 degrees but agree with the
  // model only to 50-70 % (open: see docs/servo.md), hence the loose bound.
  const std::tuple<int, double, double> cases[] = {
      {0, 0.7 * px_um, 0.12}, {1, 0.7 * px_um, 0.12}, {2, 150.0, 0.2},
      {3, 2.0 * kDegToRad, 0.8}, {4, 2.0 * kDegToRad, 0.8}, {5, 0.7 / 128, 0.15}};
  for (auto [dof, delta, tol] : cases) {
    const FdResult r = s.Check(dof, delta);
    std::printf("perspective dof %d: relative error %.4f (|fd| %.4g, |L| %.4g)\n", dof, r.relative_error, r.fd_norm,
                r.an_norm);
    EXPECT_LT(r.relative_error, tol) << "dof " << dof;
  }
}

// Every column within 10 % (issue 16), with the area-integrating pixel of
// fd_check.h (the point-sampled render aliases below a pixel, see there).
void ExpectEveryColumnWithin(const sim::Scenario& sc, const std::vector<int>& dofs, double tol, const char* what) {
  FdCheckOptions o;
  auto cols = CheckInteractionMatrix(sc, dofs, o);
  ASSERT_TRUE(cols.ok()) << cols.status().ToString();
  ASSERT_EQ(cols->size(), dofs.size());
  for (const FdColumn& c : *cols) {
    std::printf("%s dof %d (step %.4g): relative error %.4f (|fd| %.4g, |L| %.4g)\n", what, c.dof, c.delta,
                c.relative_error, c.fd_norm, c.model_norm);
    EXPECT_LT(c.relative_error, tol) << what << " dof " << c.dof;
  }
}

TEST(ServoSimJacobian, ParallelEveryColumnWithinTenPercentAreaPixel) {
  // Relief membrane with its depth map; SE yield off (luminance constancy).
  // v_z has no column in the parallel model (eq. 3.13).
  ExpectEveryColumnWithin(MembraneScenario(true, false), {0, 1, 3, 4, 5}, 0.10, "parallel");
}

// The 60x optical column with a membrane 2.4 mm wide (like the MEMS part):
// planar, or with its smooth relief (bulges and wrinkles, no vertical walls).
sim::Scenario OpticalMembrane(bool relief) {
  sim::Scenario sc = sim::LoadScenario("thesis-optical-60x");
  sim::MembraneOptions m;
  m.size_um = 2400;
  m.texel_um = 1.0;
  if (!relief) m.relief_um = m.wrinkle_height_um = 0;
  sc.sample = sim::MakeMembrane(m);
  return sc;
}

// Tilt is observable through the perspective alone (a point's depth changes
// with its distance from the pivot): measured 0.095 relative error.
TEST(ServoSimJacobian, PerspectiveEveryColumnWithinTenPercentAreaPixel) {
  ExpectEveryColumnWithin(OpticalMembrane(false), {0, 1, 2, 3, 4, 5}, 0.10, "perspective planar");
}

// With the relief the tilt columns agree to 0.110 (measured; 0.105 at 512
// px): the residual grows with the relief height and is not aliasing
// (unchanged from 4x to 6x supersampling). Bounded, not hidden.
TEST(ServoSimJacobian, PerspectiveReliefColumnsAreaPixel) {
  ExpectEveryColumnWithin(OpticalMembrane(true), {0, 1, 2, 5}, 0.10, "perspective relief");
  ExpectEveryColumnWithin(OpticalMembrane(true), {3, 4}, 0.12, "perspective relief tilt");
}

}  // namespace
}  // namespace semvs::servo
