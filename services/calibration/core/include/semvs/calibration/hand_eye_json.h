#pragma once
// JSON form of a hand-eye result: what `semvs hand-eye --json` prints under
// `hand_eye` and what the service stores on disk (a restart republishes it).
#include <nlohmann/json.hpp>

#include "semvs/calibration/hand_eye.h"

namespace semvs::calibration {

// Keys: camera_R_stage (3×3 rows), px_per_um [x, y], px_per_um_sigma,
// rotation_sigma_deg [x, y, z] (stage axes), covariance (5×5 rows over δx, δy,
// δz [rad], p_x, p_y), rms_px, max_px, skew_deg, moves_used, rejected,
// error_vs_nominal {rx_deg, ry_deg, rz_deg, angle_deg} (c_R_F = nominal · error).
nlohmann::json HandEyeToJson(const HandEyeResult& r, const Eigen::Matrix3d& nominal_camera_R_stage);

// Reads back what HandEyeToJson wrote; refuses a matrix that is not a rotation.
Result<HandEyeResult> HandEyeFromJson(const nlohmann::json& j);

}  // namespace semvs::calibration
