#pragma once
// Shared by `semvs calibrate` and `semvs bench calibration`: calibrate on a
// simulator scenario at one magnification, with the truth alongside.
#include <nlohmann/json.hpp>
#include <string>

#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/sim_capture.h"
#include "semvs/common/status.h"

namespace semvs::calibration {

struct ScenarioRun {
  sim::ColumnState column;
  SimCapture capture;
  CalibrationResult result;
  double truth_px = 0, truth_py = 0;  // in the fitted model's units
  nlohmann::json json;                // ToJson(result) + truth, magnification, field, rejected, ...
};

// Renders the §2.6 pose set of `microscope`'s rig at `magnification`
// (0: the scenario's), detects, calibrates with `options`.
Result<ScenarioRun> RunScenarioCalibration(const sim::Microscope& microscope, double magnification,
                                           const SimCaptureOptions& capture, const CalibrationOptions& options);

}  // namespace semvs::calibration
