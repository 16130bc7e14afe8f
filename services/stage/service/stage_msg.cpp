#include "stage_msg.h"

#include <nlohmann/json.hpp>

#include <cstdio>

#include "semvs/dds/convert.h"

namespace semvs::stage {

Command FromMsg(const msg::StageCommand& m, uint64_t internal_id) {
  Command c;
  c.id = internal_id;
  c.requester = m.id().requester();
  switch (m.kind()) {
    case msg::STAGE_MOVE_ABSOLUTE: c.kind = CommandKind::kMoveAbsolute; break;
    case msg::STAGE_MOVE_RELATIVE: c.kind = CommandKind::kMoveRelative; break;
    case msg::STAGE_VELOCITY: c.kind = CommandKind::kVelocity; break;
    case msg::STAGE_STOP: c.kind = CommandKind::kStop; break;
    default: SEMVS_THROW_UNLESS(false, "unknown stage command kind " << static_cast<int>(m.kind()));
  }
  c.target = dds::FromMsg(m.target());
  c.twist = dds::FromMsg(m.twist());
  c.timeout_s = m.timeout_s();
  return c;
}

msg::MotionState ToMsg(MotionPhase phase) {
  switch (phase) {
    case MotionPhase::kSettled: return msg::MOTION_SETTLED;
    case MotionPhase::kMoving: return msg::MOTION_MOVING;
    case MotionPhase::kSettling: return msg::MOTION_SETTLING;
    case MotionPhase::kFault: return msg::MOTION_FAULT;
  }
  return msg::MOTION_FAULT;
}

MotionPhase FromMsg(msg::MotionState m) {
  switch (m) {
    case msg::MOTION_SETTLED: return MotionPhase::kSettled;
    case msg::MOTION_MOVING: return MotionPhase::kMoving;
    case msg::MOTION_SETTLING: return MotionPhase::kSettling;
    default: return MotionPhase::kFault;
  }
}

const char* ToString(msg::StageReplyPhase phase) {
  switch (phase) {
    case msg::STAGE_REPLY_ACCEPTED: return "accepted";
    case msg::STAGE_REPLY_REFUSED: return "refused";
    case msg::STAGE_REPLY_DONE: return "done";
    case msg::STAGE_REPLY_ABORTED: return "aborted";
  }
  return "?";
}

msg::StageState ToMsg(const StageStatus& s, uint32_t device_id, uint64_t seq, uint64_t last_request_id) {
  msg::StageState m;
  m.device_id(device_id);
  m.header().stamp(dds::NowTime());
  m.header().frame_id("stage");
  m.header().seq(seq);
  m.pose(dds::ToMsg(s.pose));
  m.velocity(dds::ToMsgTwist(s.velocity));
  m.motion(ToMsg(s.motion));
  m.last_command_id(last_request_id);
  m.fault(s.fault);
  return m;
}

std::string StateToJson(const msg::StageState& s) {
  const Pose6 p = dds::FromMsg(s.pose());
  const Twist6 v = dds::FromMsg(s.velocity());
  nlohmann::json j;
  j["pose"] = {{"x_um", p.x_um},
               {"y_um", p.y_um},
               {"z_um", p.z_um},
               {"rx_deg", p.rx_rad * kRadToDeg},
               {"ry_deg", p.ry_rad * kRadToDeg},
               {"rz_deg", p.rz_rad * kRadToDeg}};
  j["velocity"] = {{"vx_um_s", v[0]},
                   {"vy_um_s", v[1]},
                   {"vz_um_s", v[2]},
                   {"wx_deg_s", v[3] * kRadToDeg},
                   {"wy_deg_s", v[4] * kRadToDeg},
                   {"wz_deg_s", v[5] * kRadToDeg}};
  j["motion"] = ToString(FromMsg(s.motion()));
  j["last_command_id"] = s.last_command_id();
  j["fault"] = s.fault();
  j["device_id"] = s.device_id();
  j["stamp_s"] = dds::ToSeconds(s.header().stamp());
  return j.dump(2);
}

std::string StateToText(const msg::StageState& s) {
  const Pose6 p = dds::FromMsg(s.pose());
  std::string out = std::string("motion ") + ToString(FromMsg(s.motion())) + "\npose   " + p.ToStringDegrees() +
                    "\nlast command " + std::to_string(s.last_command_id());
  if (!s.fault().empty()) out += "\nfault  " + s.fault();
  return out;
}

}  // namespace semvs::stage
