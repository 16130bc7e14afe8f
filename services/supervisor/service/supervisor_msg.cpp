#include "supervisor_msg.h"

#include "semvs/common/check.h"
#include "semvs/dds/convert.h"

namespace semvs::supervisor {

namespace {
ServoReading ServoOf(const msg::ServoOutput& m) {
  ServoReading s;
  s.ok = m.status() == msg::REPLY_OK;
  s.twist = dds::FromMsg(m.twist());
  s.period_s = m.period_s() > 0 ? m.period_s() : 1.0;
  s.phase = m.phase() == msg::SERVO_PHASE_COARSE ? ServoPhase::kCoarse : ServoPhase::kFine;
  s.held_dof_mask = m.held_dof_mask();
  s.dofs_pending = m.dofs_pending();
  s.error_mean_abs = m.error_mean_abs();
  s.condition_number = m.condition_number();
  s.frame_path_ms = m.frame_path_ms();
  s.compute_ms = m.compute_ms();
  return s;
}
}  // namespace

Result<Acquired> ToAcquired(const AcquiredMsg& m, bool with_servo, bool with_tracker) {
  // The frame's header is checked against its pixels (dds::FromMsg): the
  // buffer used to be read as width x height mono8 bytes whatever its size,
  // step or encoding (a short buffer read past its end: fuzz target
  // msg_converters). mono16 is scaled to the loop's 8-bit grey.
  Result<Frame> frame = dds::FromMsg(m.frame);
  if (!frame.ok())
    return InvalidInput("frame " + std::to_string(m.frame.header().seq()) + " refused: " + frame.status().message());
  Acquired a;
  a.frame_seq = m.frame.header().seq();
  if (frame->image.type() == CV_16UC1) frame->image.convertTo(a.image, CV_8U, 1.0 / 256);
  else a.image = frame->image;  // FromMsg's own copy of the rows
  a.stage_pose = frame->stage_pose;
  // semvs-imaging renders a frame at the stage pose of its scan start (and
  // stamps that pose): the image shows the stamp, not a mid-scan pose. A
  // bridge to a column that scans while the stage moves would report its
  // scan time here (the Frame does not carry it yet).
  a.scan_s = 0;
  a.g_ok = m.dfd.status() == msg::REPLY_OK || m.dfd.status() == msg::REPLY_ACCEPTED;
  a.g = m.dfd.gradient_g();
  a.g_message = m.dfd.message();
  a.dfd_compute_ms = m.dfd.compute_ms();
  if (with_servo) a.servo = ServoOf(m.servo);
  if (with_tracker) {
    a.track.ok = m.tracker.status() == msg::TRACK_OK;
    a.track.pose = dds::FromMsg(m.tracker.pose());
  }
  a.acquire_ms = m.acquire_ms;
  a.servo_ms = m.servo_ms;
  a.dfd_ms = m.dfd_ms;
  a.frame_stamp_s = m.frame_stamp_s;
  a.frame_receipt_ms = m.frame_receipt_ms;
  return a;
}

msg::SupervisorStage ToMsg(Stage s) {
  switch (s) {
    case Stage::kDepth: return msg::SUP_STAGE_DEPTH;
    case Stage::kInPlane: return msg::SUP_STAGE_INPLANE;
    case Stage::kAll: return msg::SUP_STAGE_ALL;
    case Stage::kConverged: return msg::SUP_STAGE_CONVERGED;
    case Stage::kDiverged: return msg::SUP_STAGE_DIVERGED;
    case Stage::kLimit: break;
  }
  return msg::SUP_STAGE_LIMIT;
}

std::optional<Mode> ModeFromMsg(msg::SupervisorMode m) {
  switch (m) {
    case msg::SUP_MODE_UNSET: return std::nullopt;
    case msg::SUP_MODE_STEP: return Mode::kStep;
    case msg::SUP_MODE_CONTINUOUS: return Mode::kContinuous;
  }
  SEMVS_THROW_UNLESS(false, "mode must be SUP_MODE_STEP, SUP_MODE_CONTINUOUS or SUP_MODE_UNSET, not " << int(m));
  return std::nullopt;
}

std::optional<Law> LawFromMsg(msg::SupervisorLaw l) {
  switch (l) {
    case msg::SUP_LAW_UNSET: return std::nullopt;
    case msg::SUP_LAW_HYBRID: return Law::kHybrid;
    case msg::SUP_LAW_POSE: return Law::kPose;
  }
  SEMVS_THROW_UNLESS(false, "law must be SUP_LAW_HYBRID, SUP_LAW_POSE or SUP_LAW_UNSET, not " << int(l));
  return std::nullopt;
}

msg::SupervisorMode ToMsg(Mode m) { return m == Mode::kContinuous ? msg::SUP_MODE_CONTINUOUS : msg::SUP_MODE_STEP; }
msg::SupervisorLaw ToMsg(Law l) { return l == Law::kPose ? msg::SUP_LAW_POSE : msg::SUP_LAW_HYBRID; }

msg::SupervisorStatus StatusMsg(const std::string& phase, uint32_t iteration, const IterationRecord& rec,
                                const std::string& message, uint64_t seq) {
  msg::SupervisorStatus s;
  s.header().stamp(dds::NowTime());
  s.header().seq(seq);
  s.phase(phase);
  s.iteration(iteration);
  s.error(dds::ToMsg(rec.error));
  s.error_mean_abs(rec.error_mean_abs);
  s.acquire_ms(rec.acquire_ms);
  s.servo_ms(rec.servo_ms);
  s.dfd_ms(rec.dfd_ms);
  s.supervisor_ms(rec.supervisor_ms);
  s.frame_path_ms(rec.frame_path_ms);
  s.servo_compute_ms(rec.servo_compute_ms);
  s.dfd_compute_ms(rec.dfd_compute_ms);
  s.frame_to_command_ms(rec.frame_to_command_ms);
  s.frame_receipt_ms(rec.frame_receipt_ms);
  s.message(message);
  return s;
}

}  // namespace semvs::supervisor
