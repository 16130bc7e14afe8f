#pragma once
// IDL ↔ core for the calibration adapter: the only file of the service, with
// topics_capture.cpp, that reads or writes msg:: types.
//   CalibrationResult → msg::CalibrationResult (rt/semvs/calibration/result)
//   HandEyeResult     → msg::HandEyeResult (rt/semvs/calibration/hand_eye)
//   msg::CalibrationRequest → CalibrationJobRequest (the request's fields)
#include <cstdint>
#include <string>

#include "Calibration.h"
#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/hand_eye.h"

namespace semvs::calibration {

// A calibration request as the adapter's core-facing code sees it.
struct CalibrationJobRequest {
  bool hand_eye = false;
  std::string images_dir, pattern, model, distortion;  // "" = the service's default
  int views = 0;                                       // 0 = the service's default
};
CalibrationJobRequest FromMsg(const msg::CalibrationRequest& m);

// Row-major covariance over the estimated parameters, in IntrinsicIndex order
// (px, py, [u0, v0], [k1], [skew], [s1, s2]).
msg::CalibrationResult ToMsg(const CalibrationResult& r, double magnification);

msg::HandEyeResult ToMsg(const HandEyeResult& r, double magnification, const Eigen::Matrix3d& nominal_camera_R_stage);

}  // namespace semvs::calibration
