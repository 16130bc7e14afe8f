#pragma once
// HandEyeResult (core) → msg::HandEyeResult (rt/semvs/calibration/hand_eye).
#include "Calibration.h"
#include "semvs/calibration/hand_eye.h"

namespace semvs::calibration {

msg::HandEyeResult ToMsg(const HandEyeResult& r, double magnification, const Eigen::Matrix3d& nominal_camera_R_stage);

}  // namespace semvs::calibration
