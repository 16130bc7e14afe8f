#include <gtest/gtest.h>

#include "semvs/calibration/rig.h"

namespace semvs::calibration {
namespace {

std::vector<RigFieldSpec> Rig() {
  std::vector<RigFieldSpec> f;
  double x = 0;
  for (double s : {25.0, 10.0, 5.0, 2.0, 1.0}) {
    f.push_back({s, 9, 7, x, 0});
    x += 200;
  }
  return f;
}

TEST(RigTest, ChoosesLargestFittingField) {
  // 1000x at 512 px: 4.485 px/µm; 10 µm field diagonal 11.4 squares = 511 px > 0.92·512.
  auto f = ChooseRigField(Rig(), 4.485, 512, 512);
  ASSERT_TRUE(f.ok());
  EXPECT_DOUBLE_EQ(f->square_um, 5.0);
  EXPECT_EQ(f->Pattern().cols, 8);
  EXPECT_EQ(f->Pattern().rows, 6);
  auto low = ChooseRigField(Rig(), 1.3455, 512, 512);  // 300x
  ASSERT_TRUE(low.ok());
  EXPECT_DOUBLE_EQ(low->square_um, 25.0);
}

TEST(RigTest, FallsBackToSmallestWithBigEnoughSquares) {
  // 1 µm squares at 60 px/µm: even the smallest field overflows the frame.
  auto f = ChooseRigField(Rig(), 60, 512, 512);
  ASSERT_TRUE(f.ok());
  EXPECT_DOUBLE_EQ(f->square_um, 1.0);
}

TEST(RigTest, RefusesWhenEverySquareIsTooSmall) {
  auto f = ChooseRigField(Rig(), 0.1, 512, 512);
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kRefused);
  EXPECT_FALSE(ChooseRigField({}, 4.0, 512, 512).ok());
  EXPECT_FALSE(ChooseRigField(Rig(), -1, 512, 512).ok());
}

TEST(RigTest, PosesPutTheFieldCentreOnTheAxis) {
  const RigFieldSpec field{5, 9, 7, 120, -30};
  const auto poses = RigStagePoses(field, 8, 15);
  ASSERT_EQ(poses.size(), 8u);
  for (const auto& q : poses) {
    const Eigen::Vector3d c = q.ToIsometry() * Eigen::Vector3d(120, -30, 0);
    EXPECT_LT(c.norm(), 1e-9);
    EXPECT_LE(std::abs(q.rz_rad), 15 * kDegToRad + 1e-12);
    EXPECT_LE(std::abs(q.rx_rad), 8 * kDegToRad + 1e-12);
  }
}

}  // namespace
}  // namespace semvs::calibration
