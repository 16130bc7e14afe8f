#include "servo_msg.h"

#include <vector>

#include "semvs/common/check.h"
#include "semvs/dds/convert.h"

namespace semvs::servo {
namespace {
msg::ServoOutput Stamped(const OutputStamp& stamp) {
  msg::ServoOutput out;
  out.header().stamp(dds::NowTime());
  out.header().frame_id("sem_camera");
  out.header().seq(stamp.seq);
  out.frame_seq(stamp.frame_seq);
  out.frame_path_ms(stamp.frame_path_ms);
  out.compute_ms(stamp.compute_ms);
  return out;
}
}  // namespace

msg::ServoOutput ToMsg(const ServoOutput& r, const ServoOptions& options, const OutputStamp& stamp) {
  msg::ServoOutput out = Stamped(stamp);
  out.twist(dds::ToMsgTwist(r.twist));
  out.dof_mask(r.dof_mask);
  const auto& d = r.diagnostics;
  out.error_mean_abs(d.error_mean_abs);
  out.error_sq_sum(d.error_sq_sum);
  out.condition_number(d.condition_number);
  out.singular_values(std::vector<double>(d.singular_values.begin(), d.singular_values.begin() + d.singular_value_count));
  out.weak_dof_mask(d.weak_dof_mask);
  out.status(msg::REPLY_OK);
  out.message(r.phase == ServoPhase::kCoarse ? "coarse" : "");
  out.phase(r.phase == ServoPhase::kCoarse ? msg::SERVO_PHASE_COARSE : msg::SERVO_PHASE_FINE);
  out.held_dof_mask(d.held_dof_mask);
  out.dofs_pending(options.staged_weak_dofs && !r.next_state.weak_released && d.held_dof_mask != 0);
  out.period_s(options.period_s);
  return out;
}

msg::ServoOutput ErrorMsg(const Status& status, const OutputStamp& stamp) {
  msg::ServoOutput out = Stamped(stamp);
  out.twist(dds::ToMsgTwist(Twist6::Zero()));
  out.dof_mask(0);
  out.status(msg::REPLY_ERROR);
  out.message(status.ToString());
  return out;
}

msg::ServoDesired DesiredMsg(const DesiredImage* desired) {
  msg::ServoDesired m;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.is_set(desired != nullptr);
  if (desired) {
    m.frame_seq(desired->frame_seq());
    m.width(uint32_t(desired->width()));
    m.height(uint32_t(desired->height()));
  }
  return m;
}

ServoOptions WithGains(const msg::ServoRequest& req, ServoOptions o) {
  o.gain = req.gain();
  o.mu = req.mu();
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), why);
  return o;
}

ServoOptions WithLaw(const msg::ServoRequest& req, ServoOptions o) {
  o.coarse.enabled = req.coarse();
  if (req.law() != msg::SERVO_LAW_UNSET) {
    const auto law = FromMsg(req.law());
    SEMVS_THROW_UNLESS(law, "law must be SERVO_LAW_GN, SERVO_LAW_LM or UNSET, not " << int(req.law()));
    o.law = *law;
    if (req.jacobian() != msg::SERVO_JACOBIAN_UNSET) {
      const auto jac = FromMsg(req.jacobian());
      SEMVS_THROW_UNLESS(jac, "jacobian must be SERVO_JACOBIAN_DESIRED, _CURRENT, _MEAN or UNSET, not "
                                  << int(req.jacobian()));
      o.jacobian = *jac;
    }
    o.dof_mask = req.dof_mask();
  }
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), why);
  return o;
}

std::optional<ControlLaw> FromMsg(msg::ServoLaw law) {
  switch (law) {
    case msg::SERVO_LAW_GN: return ControlLaw::kGaussNewton;
    case msg::SERVO_LAW_LM: return ControlLaw::kLevenbergMarquardt;
    case msg::SERVO_LAW_UNSET: break;
  }
  return std::nullopt;
}

std::optional<JacobianAt> FromMsg(msg::ServoJacobian jacobian) {
  switch (jacobian) {
    case msg::SERVO_JACOBIAN_DESIRED: return JacobianAt::kDesired;
    case msg::SERVO_JACOBIAN_CURRENT: return JacobianAt::kCurrent;
    case msg::SERVO_JACOBIAN_MEAN: return JacobianAt::kMean;
    case msg::SERVO_JACOBIAN_UNSET: break;
  }
  return std::nullopt;
}

msg::ServoLaw ToMsg(ControlLaw law) {
  return law == ControlLaw::kGaussNewton ? msg::SERVO_LAW_GN : msg::SERVO_LAW_LM;
}

msg::ServoJacobian ToMsg(JacobianAt jacobian) {
  switch (jacobian) {
    case JacobianAt::kDesired: return msg::SERVO_JACOBIAN_DESIRED;
    case JacobianAt::kCurrent: return msg::SERVO_JACOBIAN_CURRENT;
    case JacobianAt::kMean: break;
  }
  return msg::SERVO_JACOBIAN_MEAN;
}

}  // namespace semvs::servo
