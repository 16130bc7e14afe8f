#pragma once
// The calibrated camera-to-stage rotation for the servo: subscribes to
// rt/semvs/calibration/hand_eye (HandEyeResult, "state": transient local, so
// a servo started after the calibration still gets it) and keeps the latest
// valid one. The servo then builds its desired image with
// cM_F = (calibrated c_R_F, nominal translation) instead of the nominal
// transform; the translation is not observable by hand-eye with the
// parallel model and stays nominal.
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "Calibration.h"
#include "semvs/common/status.h"
#include "semvs/dds/dispatcher.h"
#include "semvs/dds/participant.h"

namespace semvs::servo {

// c_R_F of a HandEyeResult; refuses an invalid result or a matrix that is
// not a proper rotation (|RᵀR − I| > 1e-6 or det < 0).
Result<Eigen::Matrix3d> CameraRStageFromMsg(const msg::HandEyeResult& m);

class HandEyeInput {
 public:
  // `on_error` gets the reason of a refused sample (the adapter reports it on
  // the health topic); the previous valid rotation is kept then.
  HandEyeInput(dds::Participant& participant, dds::Dispatcher& dispatcher,
               std::function<void(const std::string&)> on_error);
  ~HandEyeInput();

  const std::optional<Eigen::Matrix3d>& camera_R_stage() const { return camera_R_stage_; }
  // "calibrated (rx .. ry .. rz .. deg vs nominal, N moves)" or "nominal (no hand-eye result)".
  std::string Describe() const { return description_; }

 private:
  std::unique_ptr<dds::Reader<msg::HandEyeResult>> reader_;
  std::optional<Eigen::Matrix3d> camera_R_stage_;
  std::string description_ = "nominal (no hand-eye result)";
};

}  // namespace semvs::servo
