#include "hand_eye_input.h"

#include <cstdio>

#include "Calibration.h"
#include "CalibrationPubSubTypes.h"
#include "semvs/common/pose.h"
#include "semvs/dds/topics.h"
#include "semvs/dds/types.h"

namespace semvs::servo {

Result<Eigen::Matrix3d> CameraRStageFromMsg(const msg::HandEyeResult& m) {
  if (!m.valid()) return InvalidInput("hand-eye result marked invalid");
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) r(i, k) = m.camera_R_stage()[3 * i + k];
  if (!r.allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-6 || r.determinant() < 0)
    return InvalidInput("hand-eye camera_R_stage is not a proper rotation");
  return r;
}

HandEyeInput::HandEyeInput(dds::Participant& participant, dds::Dispatcher& dispatcher,
                           std::function<void(const std::string&)> on_error) {
  reader_ = participant.MakeReader<msg::HandEyeResult>(dds::topics::kCalibrationHandEye, dds::qos::kState);
  dispatcher.On<msg::HandEyeResult>(*reader_, [this, on_error](const msg::HandEyeResult& m, const dds::SampleInfo&) {
    auto r = CameraRStageFromMsg(m);
    if (!r.ok()) {
      on_error("hand-eye result refused: " + r.status().message());
      return;
    }
    camera_R_stage_ = r.value();
    char buf[160];
    std::snprintf(buf, sizeof buf, "calibrated (rx %+.3f ry %+.3f rz %+.3f deg vs nominal, %u moves)",
                  m.error_rx_rad() * kRadToDeg, m.error_ry_rad() * kRadToDeg, m.error_rz_rad() * kRadToDeg,
                  m.moves_used());
    description_ = buf;
  });
}

HandEyeInput::~HandEyeInput() = default;

}  // namespace semvs::servo
