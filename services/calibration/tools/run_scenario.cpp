#include "run_scenario.h"

#include "semvs/calibration/json.h"

namespace semvs::calibration {

Result<ScenarioRun> RunScenarioCalibration(const sim::Microscope& microscope, double magnification,
                                           const SimCaptureOptions& capture, const CalibrationOptions& options) {
  ScenarioRun run;
  run.column = microscope.scenario().column;
  if (magnification > 0) run.column.magnification = magnification;
  auto cap = CaptureRigViews(microscope, run.column, capture);
  if (!cap.ok()) return cap.status();
  run.capture = std::move(cap).value();
  auto res = Calibrate(run.capture.views, options);
  if (!res.ok()) {
    std::string why = res.status().message();
    if (!run.capture.rejected.empty()) why += " (rejected views: " + run.capture.rejected.front() + " ...)";
    return Status(res.status().code(), why);
  }
  run.result = std::move(res).value();

  // Truth from the simulator: p = k·M (ColumnState::PixelsPerUm); with a
  // perspective rendering the focal length is f = p·W0 (sim.h).
  const double p = run.column.PixelsPerUm();
  const double w0_um = microscope.scenario().physics.nominal_wd_mm * 1000.0;
  const bool persp_model = options.model == ProjectionModel::kPerspective;
  run.truth_px = run.truth_py = persp_model ? p * w0_um : p;
  nlohmann::json& j = run.json;
  j = ToJson(run.result);
  j["scenario"] = microscope.scenario().name;
  j["magnification"] = run.column.magnification;
  j["field_square_um"] = run.capture.field.square_um;
  j["rendered_projection"] = run.column.projection == sim::Projection::kParallel ? "parallel" : "perspective";
  nlohmann::json truth = {{"px", run.truth_px}, {"py", run.truth_py}, {"px_per_um", p},
                          {"k_px_per_um_per_x", p / run.column.magnification}};
  if (persp_model) {
    truth["u0"] = (run.column.width - 1) / 2.0;
    truth["v0"] = (run.column.height - 1) / 2.0;
    truth["z_um"] = w0_um;
  }
  j["truth"] = truth;
  j["px_err_rel"] = run.result.intrinsics.px / run.truth_px - 1;
  j["py_err_rel"] = run.result.intrinsics.py / run.truth_py - 1;
  if (persp_model && !run.result.views.empty()) {
    // Table 2.2: p/(Z_1·M) is what the perspective model determines.
    const double z1 = run.result.views[0].camera_T_pattern.z_um;
    j["z1_um"] = z1;
    j["px_over_z1_m"] = run.result.intrinsics.px / (z1 * run.column.magnification);
    j["py_over_z1_m"] = run.result.intrinsics.py / (z1 * run.column.magnification);
  } else {
    j["px_over_m"] = run.result.intrinsics.px / run.column.magnification;
    j["py_over_m"] = run.result.intrinsics.py / run.column.magnification;
  }
  j["rejected"] = run.capture.rejected;
  if (capture.measure_corner_noise) j["corner_noise_px"] = run.capture.corner_noise_px;
  j["render_ms"] = run.capture.render_ms;
  j["detect_ms"] = run.capture.detect_ms;
  return run;
}

}  // namespace semvs::calibration
