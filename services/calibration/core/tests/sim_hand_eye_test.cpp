// Hand-eye on the simulator: the moves are rendered, registered and fitted
// with no truth input; the truth (the scenario's camera_T_stage and pixel
// size) is read only to check the estimate. Then the servo, given the
// calibrated transform, converges on a scenario with camera-to-stage error.
#include <gtest/gtest.h>

#include "run_hand_eye.h"

namespace semvs::calibration {
namespace {

class HandEyeSim : public ::testing::TestWithParam<const char*> {};

TEST_P(HandEyeSim, RecoversTheSimulatorsRotationWithinATenthOfADegreeAndTheScale) {
  const sim::Microscope mic(sim::LoadScenario(GetParam()));
  const Eigen::Matrix3d nominal = sim::DefaultCameraTStage(mic.scenario().physics.nominal_wd_mm).linear();
  // The scenario really has the error the issue asks for.
  ASSERT_GE(RotationAngleDeg(nominal, mic.scenario().camera_T_stage.linear()), 2.0);
  ASSERT_GT(std::abs(mic.PixelsPerUm(mic.scenario().column) / mic.scenario().column.PixelsPerUm() - 1), 0.029);

  auto run = RunScenarioHandEye(mic, HandEyeCaptureOptions{}, HandEyeOptions{});
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  EXPECT_LT(run->rotation_error_deg, 0.1) << run->json.dump(2);
  EXPECT_LT(run->scale_error, 0.005) << run->json.dump(2);
  EXPECT_GE(run->result.moves_used, 9);
  EXPECT_LT(run->result.rms_px, 0.2);
  // The reported uncertainty is honest: the error within 5 σ (σ of the angle).
  const double sigma_deg = run->result.RotationSigmaDeg().norm();
  EXPECT_GT(sigma_deg, 0);
  EXPECT_LT(run->rotation_error_deg, 5 * sigma_deg + 0.01) << "sigma " << sigma_deg;
  RecordProperty("handeye_rotation_error_deg", std::to_string(run->rotation_error_deg));
  RecordProperty("handeye_scale_error", std::to_string(run->scale_error));
}

INSTANTIATE_TEST_SUITE_P(Scenarios, HandEyeSim, ::testing::Values("handeye-sem-1000x", "handeye-sem-1000x-rz5"),
                         [](const auto& info) { return std::string(info.param) == "handeye-sem-1000x" ? "rz2p5" : "rz5"; });

TEST(HandEyeSimRefusals, TexturelessSceneRefusedWithTheReason) {
  const sim::Microscope mic(sim::LoadScenario("textureless"));
  auto run = RunScenarioHandEye(mic, HandEyeCaptureOptions{}, HandEyeOptions{});
  ASSERT_FALSE(run.ok());
  EXPECT_NE(run.status().message().find("no texture"), std::string::npos) << run.status().message();
}

TEST(HandEyeSimRefusals, MovesTooLongForTheFrameAreNotRegistered) {
  const sim::Microscope mic(sim::LoadScenario("handeye-sem-1000x"));
  HandEyeCaptureOptions cap;
  cap.xy_move_px = 300;  // more than the 0.35 frame the registration accepts
  auto run = RunScenarioHandEye(mic, cap, HandEyeOptions{});
  ASSERT_FALSE(run.ok());
  EXPECT_NE(run.status().message().find("exceeds"), std::string::npos) << run.status().message();
}

// With the calibrated transform the servo converges on the scenario with
// camera-to-stage error (5-DoF, no depth map: no truth input, so the start
// has the scenario's x, y, θz offsets and no tilt, see ServoCase).
TEST(HandEyeSimServo, ConvergesWithTheCalibratedTransform) {
  const sim::Microscope mic(sim::LoadScenario("handeye-sem-1000x-rz5"));
  auto run = RunScenarioHandEye(mic, HandEyeCaptureOptions{}, HandEyeOptions{});
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  const nlohmann::json cal = ServoWithCameraTStage(mic, run->calibrated_camera_T_stage, ServoCase{});
  ASSERT_FALSE(cal.contains("error")) << cal.dump();
  EXPECT_TRUE(cal["converged"].get<bool>()) << cal.dump(2);
  EXPECT_TRUE(cal["success"].get<bool>()) << cal.dump(2);
  EXPECT_LT(std::abs(cal["final_error"]["x_um"].get<double>()), 0.1) << cal.dump(2);
  EXPECT_LT(std::abs(cal["final_error"]["y_um"].get<double>()), 0.1) << cal.dump(2);
  EXPECT_LT(std::abs(cal["final_error"]["rz_deg"].get<double>()), 0.005) << cal.dump(2);
  const nlohmann::json nom = ServoWithCameraTStage(mic, run->nominal_camera_T_stage, ServoCase{});
  RecordProperty("calibrated", cal.dump());
  RecordProperty("nominal", nom.dump());
  std::printf("calibrated: %s\nnominal:    %s\n", cal.dump().c_str(), nom.dump().c_str());
}

}  // namespace
}  // namespace semvs::calibration
