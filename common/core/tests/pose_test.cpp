#include <gtest/gtest.h>

#include "semvs/common/check.h"
#include "semvs/common/pose.h"

namespace semvs {
namespace {

TEST(Pose6, IsometryRoundTrip) {
  const Pose6 p{10, -3, 120, -0.2 * kDegToRad, 0.5 * kDegToRad, -3 * kDegToRad};
  const Pose6 q = Pose6::FromIsometry(p.ToIsometry());
  EXPECT_NEAR((p.AsVector() - q.AsVector()).norm(), 0, 1e-12);
}

TEST(Pose6, RotationOrderIsZYX) {
  const Pose6 p{0, 0, 0, 0.1, 0.2, 0.3};
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX())).toRotationMatrix();
  EXPECT_NEAR((p.ToIsometry().linear() - R).norm(), 0, 1e-12);
}

TEST(Pose6, ParseCli) {
  const Pose6 p = Pose6::ParseCliDegrees("10,3,120,-0.2,0.5,-3");
  EXPECT_DOUBLE_EQ(p.z_um, 120);
  EXPECT_NEAR(p.rz_rad, -3 * kDegToRad, 1e-15);
  EXPECT_THROW(Pose6::ParseCliDegrees("1,2,3"), InputError);
  EXPECT_THROW(Pose6::ParseCliDegrees("1,2,3,4,5,x"), InputError);
  EXPECT_THROW(Pose6::ParseCliDegrees("1,2,3,4,5,nan"), InputError);
}

TEST(TwistTransform, MatchesFiniteMotion) {
  // A point fixed in frame b moves with twist V_b; expressed in a it must
  // move with the transformed twist.
  Pose6 ab{5, -7, 11, 0.1, -0.2, 0.3};
  const Eigen::Isometry3d a_T_b = ab.ToIsometry();
  Twist6 vb;
  vb << 1, 2, -1, 0.01, -0.02, 0.03;
  const Twist6 va = TwistTransform(a_T_b) * vb;
  const double dt = 1e-6;
  // Motion of frame b's origin, seen in a, for a twist expressed in b at b's origin.
  const Eigen::Isometry3d moved = a_T_b * IntegrateTwist(vb, dt);
  const Eigen::Vector3d dp = (moved.translation() - a_T_b.translation()) / dt;
  // Velocity of the point at b's origin in a: v_a + w_a x t.
  const Eigen::Vector3d expect = va.head<3>() + va.tail<3>().cross(a_T_b.translation());
  EXPECT_NEAR((dp - expect).norm(), 0, 1e-4);
}

}  // namespace
}  // namespace semvs
