// Against the embedded simulator (independent renderer): known p recovered
// from rendered, detected views; noise-free and noisy.
#include <gtest/gtest.h>

#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/sim_capture.h"

namespace semvs::calibration {
namespace {

TEST(SimCalibrationTest, ParallelRecoversPixelSizeAt1000x) {
  const sim::Scenario sc = sim::LoadScenario("calibration-rig");
  const sim::Microscope mic(sc);
  SimCaptureOptions cap;
  cap.views = 4;
  auto views = CaptureRigViews(mic, sc.column, cap);
  ASSERT_TRUE(views.ok()) << views.status().ToString();
  ASSERT_EQ(views->views.size(), 4u);
  auto r = Calibrate(views->views, CalibrationOptions{});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const double truth = sc.column.PixelsPerUm();
  EXPECT_NEAR(r->intrinsics.px, truth, 1e-3 * truth);
  EXPECT_NEAR(r->intrinsics.py, truth, 1e-3 * truth);
  EXPECT_LT(r->rms_px, 0.3);
}

TEST(SimCalibrationTest, ScenarioWithoutRigRefused) {
  const sim::Scenario sc = sim::LoadScenario("textureless");
  const sim::Microscope mic(sc);
  auto views = CaptureRigViews(mic, sc.column, SimCaptureOptions{});
  ASSERT_FALSE(views.ok());
  EXPECT_NE(views.status().message().find("no calibration rig"), std::string::npos);
}

TEST(SimCalibrationTest, IdenticalStagePosesRefused) {
  const sim::Scenario sc = sim::LoadScenario("calibration-rig");
  const sim::Microscope mic(sc);
  SimCaptureOptions cap;
  cap.views = 1;
  auto one = CaptureRigViews(mic, sc.column, cap);
  ASSERT_TRUE(one.ok());
  ASSERT_EQ(one->views.size(), 1u);
  std::vector<ViewObservation> same(4, one->views[0]);
  auto r = Calibrate(same, CalibrationOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("same pose"), std::string::npos);
}

}  // namespace
}  // namespace semvs::calibration
