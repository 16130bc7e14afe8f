#include <gtest/gtest.h>

#include "semvs/calibration/sweep.h"

namespace semvs::calibration {
namespace {

TEST(SweepTest, ExactLinearGivesKAndZeroSpread) {
  std::vector<SweepPoint> pts;
  for (double m : {300.0, 1000.0, 10000.0}) pts.push_back({m, 0.00897 * m, 0.009 * m, 0.2});
  auto f = FitMagnificationSweep(pts);
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->kx, 0.00897, 1e-15);
  EXPECT_NEAR(f->ky, 0.009, 1e-15);
  EXPECT_NEAR(f->kx_ls, 0.00897, 1e-15);
  EXPECT_NEAR(f->kx_spread_rel, 0, 1e-12);
  EXPECT_NEAR(f->kx_max_dev_rel, 0, 1e-12);
}

TEST(SweepTest, SpreadReflectsDeviation) {
  std::vector<SweepPoint> pts = {{500, 4.5, 4.5, 0}, {1000, 9.0, 9.0, 0}, {2000, 18.36, 18.0, 0}};
  auto f = FitMagnificationSweep(pts);
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->kx, (0.009 + 0.009 + 0.00918) / 3, 1e-12);
  EXPECT_GT(f->kx_spread_rel, 0.005);
  EXPECT_NEAR(f->kx_max_dev_rel, (0.00918 - f->kx) / f->kx, 1e-12);
  EXPECT_NEAR(f->ky_spread_rel, 0, 1e-12);
}

TEST(SweepTest, OneMagnificationRefused) {
  EXPECT_FALSE(FitMagnificationSweep({{1000, 9, 9, 0}, {1000, 9.1, 9, 0}}).ok());
  EXPECT_FALSE(FitMagnificationSweep({}).ok());
  EXPECT_FALSE(FitMagnificationSweep({{1000, 9, 9, 0}, {0, 9, 9, 0}}).ok());
}

}  // namespace
}  // namespace semvs::calibration
