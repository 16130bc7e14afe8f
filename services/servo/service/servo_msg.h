#pragma once
// IDL ↔ core for the servo adapter: the only file of semvs-servo's request
// and output handling that reads or writes msg:: types (depth_map_input and
// hand_eye_input convert their own topics).
#include <cstdint>
#include <optional>

#include "Servo.h"
#include "semvs/common/status.h"
#include "semvs/servo/photometric.h"

namespace semvs::servo {

// Where a ServoOutput comes from (the frame and the wall-clock path to the servo).
struct OutputStamp {
  uint64_t seq = 0;        // the servo's output counter
  uint64_t frame_seq = 0;  // the consumed frame's header seq
  double frame_path_ms = 0;
  double compute_ms = 0;   // the servo's own processing of the frame (handler start → output ready)
};

// A served frame: twist, DoFs, diagnostics, phase, held/pending DoFs, period.
msg::ServoOutput ToMsg(const ServoOutput& r, const ServoOptions& options, const OutputStamp& stamp);
// A frame that could not be served: zero twist, dof_mask 0, REPLY_ERROR and the reason.
msg::ServoOutput ErrorMsg(const Status& status, const OutputStamp& stamp);
// The desired image's state (nullptr: none set).
msg::ServoDesired DesiredMsg(const DesiredImage* desired);

// SERVO_SET_GAINS / SERVO_SET_LAW applied to `o`; throws InputError on an
// unknown law/jacobian value or options that do not validate. SET_LAW:
// `coarse` always applies; SERVO_LAW_UNSET keeps the law, the Jacobian and
// the DoF mask; SERVO_JACOBIAN_UNSET keeps the Jacobian.
ServoOptions WithGains(const msg::ServoRequest& req, ServoOptions o);
ServoOptions WithLaw(const msg::ServoRequest& req, ServoOptions o);

// The wire enums ↔ the core's (UNSET: std::nullopt, "keep the service's").
std::optional<ControlLaw> FromMsg(msg::ServoLaw law);
std::optional<JacobianAt> FromMsg(msg::ServoJacobian jacobian);
msg::ServoLaw ToMsg(ControlLaw law);
msg::ServoJacobian ToMsg(JacobianAt jacobian);

}  // namespace semvs::servo
