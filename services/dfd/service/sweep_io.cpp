#include "sweep_io.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "semvs/dds/convert.h"
#include "semvs/dds/topics.h"

namespace semvs::dfd {

SweepIo::SweepIo(dds::Participant& participant, dds::Dispatcher& dispatcher, double stage_timeout_s,
                 double frame_timeout_s)
    : participant_(participant),
      dispatcher_(dispatcher),
      stage_timeout_s_(stage_timeout_s),
      frame_timeout_s_(frame_timeout_s) {}

void SweepIo::OnFrame(const dds::FrameRef& ref, const EstimatorOutput& out) {
  const Frame& frame = ref.frame;
  const bool at_pose = !capture_expect_z_ || !frame.stage_pose ||
                       std::abs(frame.stage_pose->z_um - *capture_expect_z_) <= capture_tol_um_;
  if (capture_ && frame.seq >= capture_min_seq_ && at_pose) {
    if (capture_sets_start_ && frame.stage_pose) start_z_ = frame.stage_pose->z_um;
    capture_sets_start_ = false;
    capture_->set_value({ref.Keep(), out.status.ok() ? std::optional<FrameEstimate>(out.estimate) : std::nullopt});
    capture_.reset();
  }
  last_seq_ = frame.seq;
  last_stage_z_ = frame.stage_pose ? std::optional<double>(frame.stage_pose->z_um) : std::nullopt;
}

void SweepIo::Begin(double z_step_um) {
  if (!stage_) stage_ = std::make_unique<StageClient>(participant_, dds::topics::kStageCommand);
  start_z_ = last_stage_z_;
  capture_tol_um_ = std::max(0.5, 0.25 * z_step_um);
}

Status SweepIo::MoveZ(double dz_um) {
  const auto stage_timeout = std::chrono::milliseconds(static_cast<int>(stage_timeout_s_ * 1000));
  msg::StageCommand c;
  c.kind(msg::STAGE_MOVE_RELATIVE);
  Pose6 d;
  d.z_um = dz_um;
  c.target(dds::ToMsg(d));
  uint64_t id = 0;
  auto first = stage_->Call(c, stage_timeout, &id);
  if (!first.ok()) return first.status();
  if (first->phase() == msg::STAGE_REPLY_REFUSED) return Refused("stage refused: " + first->status().message());
  if (first->phase() == msg::STAGE_REPLY_DONE) return Status::Ok();
  auto done = stage_->WaitReply(id, stage_timeout);
  if (!done.ok()) return done.status();
  if (done->phase() != msg::STAGE_REPLY_DONE) return Failed("stage move aborted: " + done->status().message());
  return Status::Ok();
}

Result<Captured> SweepIo::CaptureAt(double offset_um) { return Capture(offset_um, false); }

Result<Captured> SweepIo::Capture(double offset_um, bool at_start) {
  const auto frame_timeout = std::chrono::milliseconds(static_cast<int>(frame_timeout_s_ * 1000));
  auto p = std::make_shared<std::promise<Captured>>();
  std::future<Captured> fut = p->get_future();
  dispatcher_.Post([this, p, offset_um, at_start] {
    capture_ = p;
    capture_min_seq_ = last_seq_ + 2;  // skip a frame scanned during the move
    capture_expect_z_ = start_z_ ? std::optional<double>(*start_z_ + offset_um) : std::nullopt;
    capture_sets_start_ = at_start && !start_z_;
  });
  if (fut.wait_for(frame_timeout) != std::future_status::ready) {
    dispatcher_.Post([this] { capture_.reset(); });
    return Timeout("no frame within " + std::to_string(frame_timeout_s_) + " s");
  }
  return fut.get();
}

SweepResult SweepIo::Drive(const SweepPlan& plan, const std::atomic<bool>& cancel,
                           const std::function<void(double, Captured&&)>& on_frame) {
  // Frames seen before Begin may carry no pose (scanned before imaging
  // heard from the stage): without a start z no capture below could be
  // checked against its pose, and under load a frame queued from before a
  // move would pass the sequence rule alone. One frame before the first move
  // gives the start z whenever frames are stamped.
  {
    auto start = Capture(0, true);
    if (!start.ok()) return {start.status(), Status::Ok()};
  }
  Status status = Status::Ok();
  double at = 0;  // current offset from the start pose
  for (int i = 0; i < plan.steps && status.ok() && !cancel; ++i) {
    const double z = plan.z_from_um + i * plan.z_step_um;
    status = MoveZ(z - at);
    if (!status.ok()) break;
    at = z;
    auto c = CaptureAt(at);
    if (!c.ok()) {
      status = c.status();
      break;
    }
    on_frame(z, std::move(c).value());
  }
  if (cancel && status.ok()) status = Cancelled("sweep cancelled");
  return {status, at != 0 ? MoveZ(-at) : Status::Ok()};
}

}  // namespace semvs::dfd
