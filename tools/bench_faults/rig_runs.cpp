// The rig's requests: teach, position, the stage reset, the stage's rest.
#include <cstdio>

#include "rig.h"
#include "semvs/dds/convert.h"

namespace semvs::bench_faults {

using namespace std::chrono_literals;

namespace {
using Ms = std::chrono::milliseconds;
}

Result<msg::SupervisorReply> Rig::WaitFinal(uint64_t id, Ms timeout) {
  const auto deadline = dds::Clock::now() + timeout;
  while (true) {
    const auto left = std::chrono::duration_cast<Ms>(deadline - dds::Clock::now());
    if (left <= Ms(0)) return Timeout("no final reply within " + std::to_string(timeout.count()) + " ms");
    Result<msg::SupervisorReply> r = Status(StatusCode::kTimeout, "");
    try {
      r = sup_->WaitReplyAny(id, left);
    } catch (const std::runtime_error& e) {
      return Failed(e.what());
    }
    if (!r.ok()) return r.status();
    if (r->status().code() != msg::REPLY_ACCEPTED) return r;
  }
}

Status Rig::Teach(std::chrono::seconds timeout) {
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  uint64_t id = 0;
  Result<msg::SupervisorReply> r = Status(StatusCode::kTimeout, "");
  try {
    r = sup_->Call(req, 20s, &id);
  } catch (const std::runtime_error& e) {
    return Failed(std::string("teach: ") + e.what());
  }
  if (r.ok() && r->status().code() == msg::REPLY_ACCEPTED) r = WaitFinal(id, timeout);
  if (!r.ok()) return Failed("teach: " + r.status().ToString());
  if (r->status().code() != msg::REPLY_OK) return Failed("teach: " + r->status().message());
  msg::StageState st;
  if (!stage_state_->WaitTake(&st, 5000ms)) return Failed("teach: no stage state");
  taught_pose_ = dds::FromMsg(st.pose());
  return Status::Ok();
}

Result<uint64_t> Rig::StartPosition(const Pose6& offset, bool continuous) {
  msg::SupervisorRequest req;
  req.kind(msg::SUP_POSITION);
  req.move_to_start(true);
  req.start_offset(dds::ToMsg(offset));
  req.mode(continuous ? msg::SUP_MODE_CONTINUOUS : msg::SUP_MODE_STEP);
  req.coarse(true);
  {
    msg::SupervisorStatus old;
    dds::SampleInfo info;
    while (status_->TakeNext(&old, &info)) {
    }
  }
  uint64_t id = 0;
  Result<msg::SupervisorReply> r = Status(StatusCode::kTimeout, "");
  try {
    r = sup_->Call(req, 20s, &id);
  } catch (const std::runtime_error& e) {
    return Failed(std::string("position: ") + e.what());
  }
  if (!r.ok()) return Failed("position: " + r.status().ToString());
  if (r->status().code() != msg::REPLY_ACCEPTED) return Failed("position not accepted: " + r->status().message());
  return id;
}

bool Rig::WaitIteration(uint32_t n, std::chrono::seconds timeout) {
  const auto deadline = dds::Clock::now() + timeout;
  msg::SupervisorStatus s;
  while (dds::Clock::now() < deadline)
    if (status_->WaitTake(&s, 200ms) && s.iteration() >= n) return true;
  return false;
}

Status Rig::ResetStage(std::chrono::seconds timeout) {
  if (!taught_pose_) return Failed("stage reset: nothing taught");
  msg::StageCommand c;
  c.kind(msg::STAGE_MOVE_ABSOLUTE);
  c.target(dds::ToMsg(*taught_pose_));
  uint64_t id = 0;
  auto r = stage_->Call(c, Ms(timeout), &id);
  while (r.ok() && r->phase() == msg::STAGE_REPLY_ACCEPTED) r = stage_->WaitReply(id, Ms(timeout));
  if (!r.ok()) return Failed("stage reset: " + r.status().ToString());
  if (r->phase() != msg::STAGE_REPLY_DONE) return Failed("stage reset: " + r->status().message());
  return Status::Ok();
}

Status Rig::PositionConverges(const Pose6& offset, bool continuous, std::chrono::seconds timeout) {
  if (Status s = ResetStage(60s); !s.ok()) return s;
  auto id = StartPosition(offset, continuous);
  if (!id.ok()) return id.status();
  auto r = WaitFinal(*id, Ms(timeout));
  if (!r.ok()) return Failed("position: " + r.status().ToString());
  if (r->status().code() != msg::REPLY_OK || !r->converged())
    return Failed("position did not converge: " + r->status().message());
  return Status::Ok();
}

std::optional<double> Rig::StageRestAfter(dds::Clock::time_point since, Ms timeout) {
  msg::StageState st;
  dds::SampleInfo info;
  uint64_t seen = 0;
  while (stage_state_->TakeNext(&st, &info))
    if (info.valid_data) seen = std::max<uint64_t>(seen, st.header().seq());
  const auto deadline = dds::Clock::now() + timeout;
  while (dds::Clock::now() < deadline) {
    if (!stage_state_->WaitTake(&st, std::chrono::duration_cast<Ms>(deadline - dds::Clock::now()), &info)) break;
    if (info.valid_data && st.header().seq() > seen && st.motion() != msg::MOTION_MOVING)
      return std::chrono::duration<double>(dds::Clock::now() - since).count();
  }
  return std::nullopt;
}

}  // namespace semvs::bench_faults
