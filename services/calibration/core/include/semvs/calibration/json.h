#pragma once
// JSON form of a calibration result: what `semvs calibrate --json` prints and
// what the service stores on disk (so a restart keeps the last result).
#include <nlohmann/json.hpp>

#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/sweep.h"
#include "semvs/common/status.h"

namespace semvs::calibration {

// Keys: model, px, py, (u0, v0: perspective), the estimated distortion terms
// (k1, skew, s1, s2), rms_px, views[] {name, points, rms_px, max_px, pose},
// solve_ms, stddev{}, covariance{params, matrix}, distortion_max_px,
// depth_observable, notes, iterations, initial{}, image{width, height}.
nlohmann::json ToJson(const CalibrationResult& result);
nlohmann::json ToJson(const SweepFit& fit);

// Reads back what ToJson wrote (fields the service needs to republish).
Result<CalibrationResult> CalibrationResultFromJson(const nlohmann::json& j);

}  // namespace semvs::calibration
