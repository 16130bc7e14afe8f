// Projection model and cost Jacobians: autodiff vs the analytic explicit form
// of eq. 2.34, and the full reprojection cost vs finite differences (Ceres's
// GradientChecker).
#include <ceres/autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/model.h"

namespace semvs::calibration {
namespace {

Intrinsics DistortedParallel() {
  Intrinsics xi;
  xi.px = 4.6;
  xi.py = 4.5;
  xi.u0 = 255.5;
  xi.v0 = 255.5;
  xi.k1 = 2e-6;    // µm^-2: ~1 px at the corner of a 110 µm field
  xi.skew = 0.02;
  xi.s1 = -1e-6;
  xi.s2 = 1.5e-6;
  return xi;
}

Intrinsics DistortedPerspective() {
  Intrinsics xi;
  xi.px = 536;
  xi.py = 540;
  xi.u0 = 320;
  xi.v0 = 240;
  xi.k1 = -0.28;
  xi.skew = 0.5;
  xi.s1 = 0.01;
  xi.s2 = -0.02;
  return xi;
}

TEST(ModelTest, NoDistortionIsEq2_11) {
  Intrinsics xi;
  xi.px = 8.97;
  xi.py = 9.1;
  xi.u0 = 100;
  xi.v0 = 50;
  const auto a = xi.AsArray();
  double uv[2];
  DistortAndScale(a.data(), 3.0, -2.0, uv);
  EXPECT_DOUBLE_EQ(uv[0], 100 + 8.97 * 3.0);
  EXPECT_DOUBLE_EQ(uv[1], 50 - 9.1 * 2.0);
}

TEST(ModelTest, PerspectiveBehindCameraIsRejected) {
  const double Xc[3] = {1, 2, -5};
  double x, y;
  EXPECT_FALSE(Normalize(ProjectionModel::kPerspective, Xc, &x, &y));
  EXPECT_TRUE(Normalize(ProjectionModel::kParallel, Xc, &x, &y));
}

// The analytic ∂(u,v)/∂ξ (explicit eq. 2.34) against autodiff of the model.
void CheckIntrinsicsJacobian(const Intrinsics& xi, double x, double y) {
  using Jet = ceres::Jet<double, kNumIntrinsics>;
  const auto a = xi.AsArray();
  Jet xj[kNumIntrinsics];
  for (int k = 0; k < kNumIntrinsics; ++k) xj[k] = Jet(a[k], k);
  Jet uv[2];
  DistortAndScale(xj, Jet(x), Jet(y), uv);
  const auto J = IntrinsicsJacobian(xi, x, y);
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < kNumIntrinsics; ++k)
      EXPECT_NEAR(J(r, k), uv[r].v[k], 1e-9 * (1 + std::abs(uv[r].v[k]))) << "row " << r << " " << IntrinsicName(k);
}

TEST(ModelTest, AnalyticIntrinsicsJacobianMatchesAutodiffParallel) {
  for (double x : {-50.0, 0.0, 37.0})
    for (double y : {-41.0, 12.0}) CheckIntrinsicsJacobian(DistortedParallel(), x, y);
}

TEST(ModelTest, AnalyticIntrinsicsJacobianMatchesAutodiffPerspective) {
  for (double x : {-0.4, 0.0, 0.3})
    for (double y : {-0.25, 0.2}) CheckIntrinsicsJacobian(DistortedPerspective(), x, y);
}

TEST(ModelTest, ExplicitJacobianReducesToEq2_33WithoutDistortion) {
  Intrinsics xi;
  xi.px = 500;
  xi.py = 510;
  const auto J = IntrinsicsJacobian(xi, 0.1, -0.2);
  EXPECT_DOUBLE_EQ(J(0, kPx), 0.1);
  EXPECT_DOUBLE_EQ(J(1, kPy), -0.2);
  EXPECT_DOUBLE_EQ(J(0, kU0), 1);
  EXPECT_DOUBLE_EQ(J(1, kV0), 1);
  EXPECT_DOUBLE_EQ(J(0, kPy), 0);
  EXPECT_DOUBLE_EQ(J(1, kPx), 0);
}

// The cost function the solver uses, against central finite differences.
void CheckCostGradient(ProjectionModel model, const Intrinsics& xi_truth, const Eigen::Vector3d& X_w,
                       double pose[6]) {
  ceres::AutoDiffCostFunction<ReprojectionResidual, 2, kNumIntrinsics, 6> cost(
      new ReprojectionResidual(model, X_w, Eigen::Vector2d(100, 120)));
  auto xi = xi_truth.AsArray();
  std::vector<double*> params = {xi.data(), pose};
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-7;
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&cost, no_manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(params.data(), 1e-6, &results)) << results.error_log;
  EXPECT_LT(results.maximum_relative_error, 1e-6);
}

TEST(ModelTest, ParallelCostJacobianMatchesFiniteDifferences) {
  double pose[6] = {0.05, -0.1, 0.4, -30, 25, 0};
  CheckCostGradient(ProjectionModel::kParallel, DistortedParallel(), Eigen::Vector3d(40, 30, 0), pose);
}

TEST(ModelTest, PerspectiveCostJacobianMatchesFiniteDifferences) {
  double pose[6] = {0.2, -0.1, 0.3, -40, 25, 500};
  CheckCostGradient(ProjectionModel::kPerspective, DistortedPerspective(), Eigen::Vector3d(60, 30, 0), pose);
}

TEST(ModelTest, ParallelResidualDoesNotDependOnDepth) {
  // Third column of eq. 2.35 is null: t_z has no effect on the parallel residual.
  ReprojectionResidual r(ProjectionModel::kParallel, Eigen::Vector3d(10, 20, 0), Eigen::Vector2d(0, 0));
  const auto xi = DistortedParallel().AsArray();
  const double p1[6] = {0.1, 0.05, 0.3, 1, 2, 0}, p2[6] = {0.1, 0.05, 0.3, 1, 2, 5000};
  double e1[2], e2[2];
  ASSERT_TRUE(r(xi.data(), p1, e1));
  ASSERT_TRUE(r(xi.data(), p2, e2));
  EXPECT_DOUBLE_EQ(e1[0], e2[0]);
  EXPECT_DOUBLE_EQ(e1[1], e2[1]);
}

TEST(ModelTest, ParsesDistortionAndModel) {
  auto d = DistortionTerms::Parse("spiral,radial");
  ASSERT_TRUE(d.ok());
  EXPECT_TRUE(d->radial);
  EXPECT_TRUE(d->spiral);
  EXPECT_FALSE(d->skew);
  EXPECT_EQ(d->ToString(), "radial,spiral");
  EXPECT_FALSE(DistortionTerms::Parse("radial,tangential").ok());
  EXPECT_TRUE(DistortionTerms::Parse("none").ok());
  EXPECT_FALSE(ParseProjectionModel("orthographic").ok());
  EXPECT_TRUE(ParseProjectionModel("parallel").ok());
}

TEST(ModelTest, MaxDistortionIsZeroWithoutDistortionAndGrowsWithK1) {
  Intrinsics xi;
  xi.px = xi.py = 4.5;
  xi.u0 = xi.v0 = 255.5;
  EXPECT_NEAR(MaxDistortionPx(ProjectionModel::kParallel, xi, 512, 512), 0, 1e-12);
  xi.k1 = 1e-6;
  // corner: x = y = 255.5/4.5 µm, r² = 2x², displacement = p·k1·x·r²·√2
  const double x = 255.5 / 4.5;
  EXPECT_NEAR(MaxDistortionPx(ProjectionModel::kParallel, xi, 512, 512), 4.5 * 1e-6 * x * 2 * x * x * std::sqrt(2.0),
              1e-9);
}

}  // namespace
}  // namespace semvs::calibration
