#include "run_hand_eye.h"

#include <chrono>

#include "semvs/calibration/hand_eye_json.h"
#include "semvs/servo/closed_loop.h"

namespace semvs::calibration {
namespace {

nlohmann::json TruthJson(const sim::Microscope& microscope, const sim::ColumnState& column,
                         const Eigen::Matrix3d& nominal) {
  const Eigen::Matrix3d r = microscope.scenario().camera_T_stage.linear();
  const Pose6 e = RotationErrorVsNominal(nominal, r);
  const double p = microscope.PixelsPerUm(column);
  return {{"px_per_um", p},
          {"scale_vs_nominal", p / column.PixelsPerUm() - 1},
          {"error_vs_nominal",
           {{"rx_deg", e.rx_rad * kRadToDeg},
            {"ry_deg", e.ry_rad * kRadToDeg},
            {"rz_deg", e.rz_rad * kRadToDeg},
            {"angle_deg", RotationAngleDeg(nominal, r)}}}};
}

}  // namespace

Result<HandEyeRun> RunScenarioHandEye(const sim::Microscope& microscope, const HandEyeCaptureOptions& capture,
                                      const HandEyeOptions& options) {
  const sim::Scenario& sc = microscope.scenario();
  const auto t0 = std::chrono::steady_clock::now();
  auto cap = CaptureHandEyeMoves(microscope, sc.column, sc.goal_pose, capture);
  if (!cap.ok()) return cap.status();
  auto res = EstimateHandEye(cap->moves, options);
  if (!res.ok()) {
    std::string why = res.status().message();
    if (!cap->rejected.empty()) why += " (frames not registered: " + cap->rejected.front() + " ...)";
    return Status(res.status().code(), why);
  }
  HandEyeRun run;
  run.capture = std::move(cap).value();
  run.result = std::move(res).value();
  run.nominal_camera_T_stage = sim::DefaultCameraTStage(sc.physics.nominal_wd_mm);
  run.calibrated_camera_T_stage = run.result.CameraTStage(run.nominal_camera_T_stage);
  const Eigen::Matrix3d nominal = run.nominal_camera_T_stage.linear();
  // The truth, read only to report the error.
  run.rotation_error_deg = RotationAngleDeg(run.result.camera_R_stage, sc.camera_T_stage.linear());
  const double p_true = microscope.PixelsPerUm(sc.column);
  const Eigen::Vector2d scale_err = run.result.px_per_um / p_true - Eigen::Vector2d::Ones();
  run.scale_error = scale_err.cwiseAbs().maxCoeff();
  nlohmann::json& j = run.json;
  j["scenario"] = sc.name;
  j["magnification"] = sc.column.magnification;
  j["hand_eye"] = HandEyeToJson(run.result, nominal);
  j["nominal_px_per_um"] = run.capture.nominal_px_per_um;
  j["scale_vs_nominal"] = run.result.px_per_um.mean() / run.capture.nominal_px_per_um - 1;
  j["moves"] = {{"xy_um", run.capture.xy_move_um}, {"z_um", run.capture.z_move_um},
                {"registered", run.capture.moves.size()}, {"not_registered", run.capture.rejected}};
  j["truth"] = TruthJson(microscope, sc.column, nominal);
  j["handeye_rotation_error_deg"] = run.rotation_error_deg;
  j["handeye_scale_error"] = run.scale_error;
  j["handeye_scale_error_xy"] = {scale_err.x(), scale_err.y()};
  j["nominal_rotation_error_deg"] = RotationAngleDeg(nominal, sc.camera_T_stage.linear());
  j["render_ms"] = run.capture.render_ms;
  j["register_ms"] = run.capture.register_ms;
  j["ms"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  j["uses_truth"] = nlohmann::json::array();  // the truth is only compared against
  return run;
}

nlohmann::json ServoWithCameraTStage(const sim::Microscope& microscope, const Eigen::Isometry3d& camera_T_stage,
                                     const ServoCase& servo_case) {
  const sim::Scenario& sc = microscope.scenario();
  const Pose6 goal = sc.goal_pose;
  Pose6 offset = sc.start_offset;
  if (servo_case.tilt_free_start) offset.rx_rad = offset.ry_rad = 0;
  const Pose6 start = Pose6::FromVector(goal.AsVector() + offset.AsVector());
  servo::FeatureOptions feature = servo::FeatureOptionsFor(microscope, goal);
  feature.camera_T_stage = camera_T_stage;
  servo::ClosedLoopOptions loop;
  loop.dof = 5;
  loop.use_depth = servo_case.true_height_map;  // off: every pixel at the nominal depth
  loop.max_iterations = servo_case.max_iterations;
  loop.record = false;
  const auto t0 = std::chrono::steady_clock::now();
  auto r = servo::RunClosedLoop(microscope, goal, start, feature, servo::ServoOptions{}, loop);
  if (!r.ok()) return {{"error", r.status().ToString()}};
  const Pose6& e = r->final_error;
  nlohmann::json uses_truth = nlohmann::json::array();
  if (servo_case.true_height_map) uses_truth.push_back("height_map");
  return {{"converged", r->converged},
          {"start_offset", offset.ToStringDegrees()},
          {"uses_truth", uses_truth},
          {"success", r->success},
          {"iterations", r->iterations},
          {"final_error",
           {{"x_um", e.x_um},
            {"y_um", e.y_um},
            {"rx_deg", e.rx_rad * kRadToDeg},
            {"ry_deg", e.ry_rad * kRadToDeg},
            {"rz_deg", e.rz_rad * kRadToDeg}}},
          {"ms", std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count()}};
}

}  // namespace semvs::calibration
