#include "semvs/tracker/pose.h"

#include <gtest/gtest.h>

#include <limits>

#include "semvs/tracker/session.h"

namespace semvs::tracker {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<Eigen::Vector2d> Project(const std::vector<Eigen::Vector3d>& X, const Eigen::Isometry3d& T,
                                     const CameraIntrinsics& K) {
  std::vector<Eigen::Vector2d> x;
  for (const auto& p : X) x.push_back(K.Project(T * p));
  return x;
}

// Parallel model (eq. 7.23): x, y, rz recovered exactly; z and tilt stay at
// their priors and are reported unobservable.
TEST(PoseTest, ParallelRecoversPlanarMotionAndFlagsUnobservable) {
  CameraIntrinsics K{ProjectionModel::kParallel, 4.485, 4.485, 255.5, 255.5};
  const double z_ref = 10000;
  const auto X = ObjectPoints(TemplateGrid(128, 128), K, z_ref);
  const Eigen::Isometry3d T_ref = ReferenceObjectPose({300.5, 200.5}, K, z_ref);
  Pose6 moved = Pose6::FromIsometry(T_ref);
  moved.x_um += 5.25;
  moved.y_um -= 3.5;
  moved.rz_rad += 2.0 * kDegToRad;
  const auto x = Project(X, moved.ToIsometry(), K);
  PosePrior prior{Pose6::FromIsometry(T_ref), Vector6d()};
  prior.std << kInf, kInf, kInf, 0.05, 0.05, kInf;
  auto est = EstimatePose(X, x, K, prior);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  EXPECT_NEAR(est->camera_T_object.x_um, moved.x_um, 1e-6);
  EXPECT_NEAR(est->camera_T_object.y_um, moved.y_um, 1e-6);
  EXPECT_NEAR(est->camera_T_object.rz_rad, moved.rz_rad, 1e-9);
  EXPECT_LT(est->rms_px, 1e-6);
  EXPECT_TRUE(est->observable[0] && est->observable[1] && est->observable[5]);
  EXPECT_FALSE(est->observable[2]);
  EXPECT_FALSE(est->observable[3]);
  EXPECT_FALSE(est->observable[4]);
  EXPECT_NEAR(est->std(3), 0.05, 0.005);  // the tilt keeps its prior spread
}

// Depth fusion: with the parallel model z is exactly the depth prior.
TEST(PoseTest, ParallelTakesDepthFromPrior) {
  CameraIntrinsics K{ProjectionModel::kParallel, 4.485, 4.485, 255.5, 255.5};
  const auto X = ObjectPoints(TemplateGrid(64, 64), K, 10000);
  const Eigen::Isometry3d T_ref = ReferenceObjectPose({255.5, 255.5}, K, 10000);
  const auto x = Project(X, T_ref, K);
  Pose6 mean = Pose6::FromIsometry(T_ref);
  mean.z_um = 9880;
  PosePrior prior{mean, Vector6d()};
  prior.std << kInf, kInf, 4.0, 0.05, 0.05, kInf;
  auto est = EstimatePose(X, x, K, prior);
  ASSERT_TRUE(est.ok());
  EXPECT_NEAR(est->camera_T_object.z_um, 9880, 1e-6);
  EXPECT_NEAR(est->std(2), 4.0, 1e-3);
}

// Perspective model at low magnification (eq. 7.22): all 6 DoF.
TEST(PoseTest, PerspectiveRecoversSixDof) {
  CameraIntrinsics K{ProjectionModel::kPerspective, 5000, 5000, 255.5, 255.5};
  const double z_ref = 10000;
  std::vector<Eigen::Vector2d> grid;
  for (int r = -2; r <= 2; ++r)
    for (int c = -2; c <= 2; ++c) grid.emplace_back(c * 100.0, r * 100.0);
  const auto X = ObjectPoints(grid, K, z_ref);
  const Eigen::Isometry3d T_ref = ReferenceObjectPose({255.5, 255.5}, K, z_ref);
  Pose6 moved = Pose6::FromIsometry(T_ref);
  moved.x_um += 30;
  moved.y_um -= 20;
  moved.z_um += 400;
  moved.rx_rad += 8 * kDegToRad;
  moved.ry_rad -= 6 * kDegToRad;
  moved.rz_rad += 5 * kDegToRad;
  const auto x = Project(X, moved.ToIsometry(), K);
  PosePrior prior{Pose6::FromIsometry(T_ref), Vector6d::Constant(kInf)};
  auto est = EstimatePose(X, x, K, prior);
  ASSERT_TRUE(est.ok());
  const Vector6d err = est->camera_T_object.AsVector() - moved.AsVector();
  EXPECT_LT(err.head<3>().cwiseAbs().maxCoeff(), 1e-3) << err.transpose();
  EXPECT_LT(err.tail<3>().cwiseAbs().maxCoeff(), 1e-7) << err.transpose();
  for (int d = 0; d < 6; ++d) EXPECT_TRUE(est->observable[d]) << d;
}

TEST(PoseTest, StagePoseRoundTrip) {
  const Eigen::Isometry3d C = SessionOptions::DefaultCameraTStage(10000);
  CameraIntrinsics K{ProjectionModel::kParallel, 4.485, 4.485, 255.5, 255.5};
  const Eigen::Isometry3d o_ref = ReferenceObjectPose({280, 230}, K, 10000);
  const Eigen::Vector3d pivot(0, 0, 0);
  Pose6 q_ref;
  q_ref.x_um = 3;
  q_ref.z_um = 120;
  Pose6 q;
  q.x_um = 13;
  q.y_um = -4;
  q.z_um = 60;
  q.rz_rad = -0.05;
  const Eigen::Isometry3d o = ObjectPoseFromStagePose(o_ref, C, pivot, q_ref, q);
  const Pose6 back = StagePoseFromObjectMotion(o_ref, o, C, pivot, q_ref);
  EXPECT_LT((back.AsVector() - q.AsVector()).norm(), 1e-9);
  // +x of the stage moves the image right, +y up, +z towards the column.
  EXPECT_NEAR(o.translation().x() - o_ref.translation().x(), 10 + 0, 0.5);
}

TEST(PoseTest, RefusesBadInput) {
  CameraIntrinsics K{ProjectionModel::kParallel, 4.485, 4.485, 255.5, 255.5};
  PosePrior prior{Pose6{}, Vector6d::Constant(kInf)};
  EXPECT_FALSE(EstimatePose({{0, 0, 0}}, {{0, 0}}, K, prior).ok());
  EXPECT_FALSE(EstimatePose({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 0}, {1, 0}}, K, prior).ok());
  CameraIntrinsics bad = K;
  bad.px = 0;
  EXPECT_FALSE(EstimatePose({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 0}, {1, 0}, {0, 1}}, bad, prior).ok());
}

}  // namespace
}  // namespace semvs::tracker
