#include "semvs/calibration/hand_eye_json.h"

namespace semvs::calibration {

nlohmann::json HandEyeToJson(const HandEyeResult& r, const Eigen::Matrix3d& nominal) {
  nlohmann::json rows = nlohmann::json::array(), cov = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) rows.push_back({r.camera_R_stage(i, 0), r.camera_R_stage(i, 1), r.camera_R_stage(i, 2)});
  for (int i = 0; i < 5; ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (int k = 0; k < 5; ++k) row.push_back(r.covariance(i, k));
    cov.push_back(row);
  }
  const Eigen::Vector3d sr = r.RotationSigmaDeg();
  const Eigen::Vector2d sp = r.PxPerUmSigma();
  const Pose6 e = RotationErrorVsNominal(nominal, r.camera_R_stage);
  return {{"camera_R_stage", rows},
          {"px_per_um", {r.px_per_um.x(), r.px_per_um.y()}},
          {"px_per_um_sigma", {sp.x(), sp.y()}},
          {"rotation_sigma_deg", {sr.x(), sr.y(), sr.z()}},
          {"covariance", cov},
          {"rms_px", r.rms_px},
          {"max_px", r.max_px},
          {"skew_deg", r.skew_rad * kRadToDeg},
          {"moves_used", r.moves_used},
          {"rejected", r.rejected},
          {"error_vs_nominal",
           {{"rx_deg", e.rx_rad * kRadToDeg},
            {"ry_deg", e.ry_rad * kRadToDeg},
            {"rz_deg", e.rz_rad * kRadToDeg},
            {"angle_deg", RotationAngleDeg(nominal, r.camera_R_stage)}}}};
}

Result<HandEyeResult> HandEyeFromJson(const nlohmann::json& j) {
  try {
    HandEyeResult r;
    const auto& rows = j.at("camera_R_stage");
    if (!rows.is_array() || rows.size() != 3) return InvalidInput("hand-eye JSON: camera_R_stage must be 3x3");
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) r.camera_R_stage(i, k) = rows.at(i).at(k).get<double>();
    const Eigen::Matrix3d& m = r.camera_R_stage;
    if (!m.allFinite() || (m.transpose() * m - Eigen::Matrix3d::Identity()).norm() > 1e-6 || m.determinant() < 0)
      return InvalidInput("hand-eye JSON: camera_R_stage is not a rotation");
    r.px_per_um = Eigen::Vector2d(j.at("px_per_um").at(0).get<double>(), j.at("px_per_um").at(1).get<double>());
    if (!(r.px_per_um.minCoeff() > 0) || !r.px_per_um.allFinite())
      return InvalidInput("hand-eye JSON: px_per_um must be > 0");
    const auto& cov = j.at("covariance");
    for (int i = 0; i < 5; ++i)
      for (int k = 0; k < 5; ++k) r.covariance(i, k) = cov.at(i).at(k).get<double>();
    if (!r.covariance.allFinite()) return InvalidInput("hand-eye JSON: covariance is not finite");
    r.rms_px = j.at("rms_px").get<double>();
    r.max_px = j.value("max_px", 0.0);
    r.skew_rad = j.value("skew_deg", 0.0) * kDegToRad;
    const auto& moves = j.at("moves_used");
    if (!moves.is_number_integer() || moves.get<int64_t>() < 0 || moves.get<int64_t>() > 100000)
      return InvalidInput("hand-eye JSON: moves_used must be an integer in [0, 100000]");
    r.moves_used = static_cast<int>(moves.get<int64_t>());
    r.rejected = j.value("rejected", std::vector<std::string>{});
    return r;
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(std::string("hand-eye JSON: ") + e.what());
  }
}

}  // namespace semvs::calibration
