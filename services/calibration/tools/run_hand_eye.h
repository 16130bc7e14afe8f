#pragma once
// Shared by `semvs hand-eye`, `semvs bench calibration` and the tests:
// hand-eye calibration on a simulator scenario (moves rendered in-process,
// registered, fitted), with the truth alongside only to report the error.
#include <nlohmann/json.hpp>

#include "semvs/calibration/hand_eye.h"
#include "semvs/calibration/sim_hand_eye.h"
#include "semvs/common/status.h"

namespace semvs::calibration {

struct HandEyeRun {
  HandEyeCapture capture;
  HandEyeResult result;
  Eigen::Isometry3d nominal_camera_T_stage = Eigen::Isometry3d::Identity();     // what the services assume
  Eigen::Isometry3d calibrated_camera_T_stage = Eigen::Isometry3d::Identity();  // estimate + nominal translation
  double rotation_error_deg = 0;  // estimate vs the simulator's truth
  double scale_error = 0;         // max |p_est / p_true − 1| over x, y
  nlohmann::json json;
};

// Moves from the scenario's goal pose with the scenario's column (the
// magnification setting gives the nominal pixel size of the move lengths).
Result<HandEyeRun> RunScenarioHandEye(const sim::Microscope& microscope, const HandEyeCaptureOptions& capture,
                                      const HandEyeOptions& options);

// How the servo comparison runs. Without a height map θx, θy are not
// observable with the parallel model (PHYSICS.md, "tilt") and a tilted start
// keeps the images from matching, so the lab-honest case starts without the
// scenario's tilt offset; `true_height_map` is the diagnostic with the
// simulator's depth map at the goal (a truth input: "uses_truth" says so).
struct ServoCase {
  bool true_height_map = false;
  bool tilt_free_start = true;   // the scenario's start offset with rx = ry = 0
  int max_iterations = 400;      // ~160 from the §5.3.3 offsets (x 10 µm, y 3 µm, θz −3°)
};

// The in-process servo (semvs_servo_sim, 5 DoF) from the scenario's start to
// its goal with camera_T_stage = `camera_T_stage`. JSON: converged, success,
// iterations, start_offset, final_error {x_um, y_um, rx_deg, ry_deg, rz_deg},
// uses_truth, ms; or {error} when the servo refused.
nlohmann::json ServoWithCameraTStage(const sim::Microscope& microscope, const Eigen::Isometry3d& camera_T_stage,
                                     const ServoCase& servo_case);

}  // namespace semvs::calibration
