#pragma once
// The one place where stage core types and the stage IDL (idl/Stage.idl) meet.
// Used by the service adapter (semvs-stage) and the `semvs stage` CLI.
#include <string>

#include "semvs/dds/types.h"
#include "semvs/stage/types.h"

namespace semvs::stage {

// IDL command -> core command. `internal_id` becomes Command::id (the service
// numbers commands itself: request ids are per client and may repeat).
Command FromMsg(const msg::StageCommand& m, uint64_t internal_id);

// Core status -> published state (header stamp = wall clock now).
msg::StageState ToMsg(const StageStatus& s, uint32_t device_id, uint64_t seq, uint64_t last_request_id);

msg::MotionState ToMsg(MotionPhase phase);
MotionPhase FromMsg(msg::MotionState m);
const char* ToString(msg::StageReplyPhase phase);

// The CLI's JSON view of a state: pose {x_um, y_um, z_um, rx_deg, ry_deg, rz_deg},
// velocity {vx_um_s, ..., wz_deg_s}, motion, last_command_id, fault, stamp_s.
std::string StateToJson(const msg::StageState& s);
std::string StateToText(const msg::StageState& s);

}  // namespace semvs::stage
