#include <gtest/gtest.h>

#include "semvs/servo/kinematic_stage.h"

namespace semvs::servo {
namespace {

TEST(KinematicStage, PlatePoseRoundTrips) {
  const Eigen::Vector3d pivot(10, -20, 5);
  const Pose6 q{3, 4, -5, 0.01, -0.02, 0.2};
  const Pose6 back = StagePoseFromPlate(StageTPlate(q, pivot), pivot);
  EXPECT_LT((back.AsVector() - q.AsVector()).norm(), 1e-12);
}

TEST(KinematicStage, RotationAboutTheReferencePointKeepsItFixed) {
  const Eigen::Vector3d pivot(0, 0, 0), ref(50, 0, 0);
  const Pose6 q{1, 2, 3, 0, 0, 0.1};
  Twist6 t = Twist6::Zero();
  t[5] = 0.05;
  t[3] = -0.01;
  const Pose6 q2 = ApplyTwist(q, t, 1.0, pivot, ref);
  const Eigen::Vector3d r1 = StageTPlate(q, pivot) * ref, r2 = StageTPlate(q2, pivot) * ref;
  EXPECT_LT((r1 - r2).norm(), 1e-9);
  EXPECT_NEAR(q2.rz_rad, 0.15, 1e-3);
}

TEST(KinematicStage, TranslationMovesTheReferencePoint) {
  const Eigen::Vector3d pivot(0, 0, 0), ref(0, 0, 0);
  Twist6 t = Twist6::Zero();
  t[0] = 2;
  t[1] = -1;
  const Pose6 q2 = ApplyTwist(Pose6{}, t, 0.5, pivot, ref);
  EXPECT_NEAR(q2.x_um, 1, 1e-12);
  EXPECT_NEAR(q2.y_um, -0.5, 1e-12);
  const Pose6 d = PoseDifference(Pose6{0, 0, 0, 0, 0, 3.1}, Pose6{0, 0, 0, 0, 0, -3.1});
  EXPECT_NEAR(d.rz_rad, 6.2 - 2 * M_PI, 1e-12);
}

}  // namespace
}  // namespace semvs::servo
