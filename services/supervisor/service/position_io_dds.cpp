#include "position_io_dds.h"

#include <algorithm>
#include <chrono>

#include "semvs/common/log.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/topics.h"

namespace semvs::supervisor {

using namespace std::chrono_literals;
using Ms = std::chrono::duration<double, std::milli>;
namespace topics = dds::topics;

namespace {
double SteadyNowS() { return std::chrono::duration<double>(dds::Clock::now().time_since_epoch()).count(); }
double WallNowS() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }
}  // namespace

DdsPositionIo::DdsPositionIo(dds::Participant& p, const Options& options, dds::HealthMonitor& health,
                             std::function<void()> check)
    : o_(options), check_(std::move(check)),
      frames_from_(health, "imaging", "imaging frames"), servo_from_(health, "servo", "servo outputs"),
      dfd_from_(health, "dfd", "dfd estimates"), tracker_from_(health, "tracker", "tracker states"),
      stage_from_(health, "stage", "stage states"), stage_replies_(health, "stage", "stage replies"),
      grab_replies_(health, "imaging", "imaging grab replies"), servo_replies_(health, "servo", "servo replies"),
      tracker_replies_(health, "tracker", "tracker replies") {
  status_ = p.MakeWriter<msg::SupervisorStatus>(topics::kSupervisorStatus, dds::qos::kCommand);
  stage_stop_ = p.MakeWriter<msg::StageStop>(topics::kStageStop, dds::qos::kCommand);
  stage_ = std::make_unique<dds::Client<msg::StageCommand, msg::StageReply>>(p, topics::kStageCommand);
  grab_ = std::make_unique<dds::Client<msg::GrabRequest, msg::ColumnReply>>(p, topics::kImagingGrab);
  servo_ = std::make_unique<dds::Client<msg::ServoRequest, msg::ServoReply>>(p, topics::kServoRequest);
  tracker_ = std::make_unique<dds::Client<msg::TrackerRequest, msg::TrackerReply>>(p, topics::kTrackerRequest);
  tracker_state_ = p.MakeReader<msg::TrackerState>(topics::kTrackerState, dds::qos::kImageReliable);
  frames_ = p.MakeReader<msg::Frame>(topics::kImagingFrame, dds::qos::kImageReliable);
  servo_out_ = p.MakeReader<msg::ServoOutput>(topics::kServoOutput, dds::qos::kImageReliable);
  dfd_out_ = p.MakeReader<msg::SharpnessEstimate>(topics::kDfdEstimate, dds::qos::kImageReliable);
  stage_state_ = p.MakeReader<msg::StageState>(topics::kStageState, dds::qos::kState);
  const auto wait_check = [this] {
    if (!stopping_) check_();
  };
  // Replies only from, and requests only once matched with, the bound process.
  stage_->BindServer(stage_replies_);
  grab_->BindServer(grab_replies_);
  servo_->BindServer(servo_replies_);
  tracker_->BindServer(tracker_replies_);
  stage_->SetWaitCheck(wait_check);
  grab_->SetWaitCheck(wait_check);
  servo_->SetWaitCheck(wait_check);
  tracker_->SetWaitCheck(wait_check);
}

DdsPositionIo::~DdsPositionIo() = default;

uint64_t DdsPositionIo::IgnoredSamples() const {
  uint64_t n = 0;
  for (const auto* b : {&frames_from_, &servo_from_, &dfd_from_, &tracker_from_, &stage_from_, &stage_replies_,
                        &grab_replies_, &servo_replies_, &tracker_replies_})
    n += b->ignored();
  return n;
}

std::string DdsPositionIo::IgnoredReport() const {
  std::string out;
  for (const auto* b : {&frames_from_, &servo_from_, &dfd_from_, &tracker_from_, &stage_from_, &stage_replies_,
                        &grab_replies_, &servo_replies_, &tracker_replies_}) {
    const std::string d = b->Describe();
    if (!d.empty()) out += (out.empty() ? "" : "; ") + d;
  }
  return out;
}

// Runs `f`, turning the check's and the calls' exceptions into a Status.
template <typename F>
static Status Guard(F&& f) {
  try {
    f();
    return Status::Ok();
  } catch (const RunAborted& e) {
    return Status(StatusCode::kCancelled, e.what());
  } catch (const std::exception& e) {
    return Failed(e.what());
  }
}

template <typename T, typename Pred>
bool DdsPositionIo::WaitFor(dds::Reader<T>& r, dds::WriterBinding& from, T* out, Pred pred,
                            std::chrono::milliseconds timeout) {
  const auto deadline = dds::Clock::now() + timeout;
  while (dds::Clock::now() < deadline) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
    if (!dds::WaitTakeBound(r, from, out, std::min<std::chrono::milliseconds>(left, 250ms))) {
      check_();
      continue;
    }
    if (pred(*out)) return true;
  }
  return false;
}

// `with_servo`: wait for the servo's output too (it publishes none before a desired image is set).
// `with_tracker`: wait for the tracker's state of the frame too (pose law, template set).
AcquiredMsg DdsPositionIo::AcquireMsg(const std::optional<Pose6>& expected_pose, bool with_servo, bool with_tracker) {
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(o_.frame_timeout_s * 1000));
  // A restarted service's output is volatile: wait until our readers match
  // its writers, or the first outputs it writes are lost to us.
  if (!frames_->WaitForMatch(1, timeout) || !dfd_out_->WaitForMatch(1, timeout) ||
      (with_servo && !servo_out_->WaitForMatch(1, timeout)))
    throw std::runtime_error("imaging, dfd or servo output not matched within " + std::to_string(o_.frame_timeout_s) +
                             " s");
  const auto output_wait = std::min(timeout, std::chrono::milliseconds(static_cast<int64_t>(o_.output_wait_s * 1000)));
  // Frames at a stale pose are taken anew for up to frame_timeout_s (not
  // counted as attempts): imaging follows the stage's published state, and
  // after a stage restart it follows the new stage only once its own health
  // monitor has bound it, which can come a little after ours.
  const auto stale_until = dds::Clock::now() + timeout;
  std::string stale;
  for (int attempt = 0; attempt < o_.grab_retries;) {
    check_();
    const bool last = attempt + 1 == o_.grab_retries;
    AcquiredMsg a;
    const auto t0 = dds::Clock::now();
    msg::GrabRequest g;
    g.count(1);
    uint64_t id = 0;
    auto r = grab_->Call(g, timeout, &id);
    if (!r.ok()) throw std::runtime_error("imaging grab: " + r.status().ToString());
    if (!WaitFor(*frames_, frames_from_, &a.frame, [&](const msg::Frame& f) { return f.request_id() == id; }, timeout))
      throw std::runtime_error("no frame from imaging within " + std::to_string(o_.frame_timeout_s) + " s");
    const auto t1 = dds::Clock::now();
    // Imaging stamps the header (wall clock) as it publishes; on the steady clock of NowS().
    const double age_s = WallNowS() - dds::ToSeconds(a.frame.header().stamp());
    a.frame_stamp_s = SteadyNowS() - age_s;
    a.frame_receipt_ms = 1e3 * age_s;
    const uint64_t seq = a.frame.header().seq();
    // A frame's outputs are awaited output_wait_s, and the last attempt's
    // frame_timeout_s: a frame one service never got (written before it had
    // matched the writer again, after a restart or a hang) is taken anew.
    const auto wait = last ? timeout : output_wait;
    const auto missing = [&](const char* what) {
      if (last) throw std::runtime_error(std::string("no ") + what + " for frame " + std::to_string(seq));
      spdlog::info("frame {}: no {} within {:.1f} s, taking a new frame (attempt {} of {})", seq, what,
                   Ms(wait).count() / 1000, attempt + 2, o_.grab_retries);
      ++attempt;
    };
    if (with_servo &&
        !WaitFor(*servo_out_, servo_from_, &a.servo, [&](const msg::ServoOutput& s) { return s.frame_seq() == seq; }, wait)) {
      missing("servo output");
      continue;
    }
    const auto t2 = dds::Clock::now();
    if (!WaitFor(*dfd_out_, dfd_from_, &a.dfd, [&](const msg::SharpnessEstimate& s) { return s.frame_seq() == seq; }, wait)) {
      missing("dfd estimate");
      continue;
    }
    if (with_tracker &&
        !WaitFor(*tracker_state_, tracker_from_, &a.tracker, [&](const msg::TrackerState& s) { return s.frame_seq() == seq; },
                 wait)) {
      missing("tracker state");
      continue;
    }
    const auto t3 = dds::Clock::now();
    a.acquire_ms = Ms(t1 - t0).count();
    a.servo_ms = Ms(t2 - t1).count();
    a.dfd_ms = Ms(t3 - t1).count();
    // In simulation, imaging follows the stage's published state; a frame
    // scanned before the settled state reached it is taken again.
    if (expected_pose && a.frame.stage_pose_known()) {
      const Vector6d d = dds::FromMsg(a.frame.stage_pose()).AsVector() - expected_pose->AsVector();
      if (d.head<3>().norm() > 2e-3 || d.tail<3>().norm() > 2e-6) {
        stale = fmt::format("frame {} scanned {:.4f} um / {:.6f} rad from the stage's pose", seq, d.head<3>().norm(),
                            d.tail<3>().norm());
        if (dds::Clock::now() >= stale_until) break;
        continue;
      }
    }
    return a;
  }
  throw std::runtime_error("imaging kept delivering frames at a stale stage pose for " +
                           std::to_string(o_.frame_timeout_s) + " s (last: " + stale + ")");
}

// A point-to-point move; returns once the stage reports it settled (DONE).
Pose6 DdsPositionIo::Move(msg::StageCommandKind kind, const Pose6& target) {
  msg::StageCommand c;
  c.kind(kind);
  c.target(dds::ToMsg(target));
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(o_.move_timeout_s * 1000));
  uint64_t id = 0;
  auto r = stage_->Call(c, 10s, &id);
  if (!r.ok()) throw std::runtime_error("stage refused the move: " + r.status().message());
  while (true) {
    if (r->phase() == msg::STAGE_REPLY_DONE) return dds::FromMsg(r->pose());
    if (r->phase() == msg::STAGE_REPLY_ABORTED || r->phase() == msg::STAGE_REPLY_REFUSED)
      throw std::runtime_error("stage move ended: " + r->status().message());
    r = stage_->WaitReply(id, timeout);
    if (!r.ok()) throw std::runtime_error("stage move: " + r.status().ToString());
  }
}

// The stage's pose now (its state topic: 100 Hz, keep last 1).
Pose6 DdsPositionIo::CurrentStagePose() {
  msg::StageState st;
  if (!dds::WaitTakeBound(*stage_state_, stage_from_, &st, 2000ms)) throw std::runtime_error("no stage state within 2 s");
  return dds::FromMsg(st.pose());
}

// The latest stage pose without waiting for a new sample (at most one
// state period, 10 ms, old), for the continuous loop.
Pose6 DdsPositionIo::LatestStagePose() {
  msg::StageState st;
  while (dds::TakeNextBound(*stage_state_, stage_from_, &st)) latest_stage_pose_ = dds::FromMsg(st.pose());
  if (!latest_stage_pose_) latest_stage_pose_ = CurrentStagePose();
  return *latest_stage_pose_;
}

// Stops the stage at once: a zero velocity first when a continuous run was
// streaming velocities (the stage ramps down and the watchdog is cleared),
// then the stop topic (hard brake, whatever the stage is doing). Returns the
// time until the stage reports it is not moving (ms), read only from a state
// published after the stop was sent (never from one queued before it: a dead
// stage must not look stopped), or −1 when none came within 2 s.
double DdsPositionIo::StopStageMs(const std::string& reason, std::optional<Pose6>* rest) {
  stopping_ = true;
  struct Clear {
    bool* flag;
    ~Clear() { *flag = false; }
  } clear{&stopping_};
  uint64_t seen_seq = 0;  // states already queued predate the stop
  {
    msg::StageState old;
    while (dds::TakeNextBound(*stage_state_, stage_from_, &old))
      seen_seq = std::max<uint64_t>(seen_seq, old.header().seq());
  }
  const auto t0 = dds::Clock::now();
  if (velocity_active_) {
    velocity_active_ = false;
    msg::StageCommand zero;
    zero.kind(msg::STAGE_VELOCITY);
    zero.twist(dds::ToMsgTwist(Twist6::Zero()));
    zero.timeout_s(1.0);
    auto r = stage_->Call(zero, 1000ms);  // best effort: the stop below does not depend on it
    if (!r.ok()) spdlog::warn("zero velocity not accepted: {}", r.status().ToString());
  }
  msg::StageStop stop;
  stop.device_id(0);
  stop.header().stamp(dds::NowTime());
  stop.reason("supervisor: " + reason);
  stage_stop_->Write(stop);
  msg::StageState st;
  const auto deadline = t0 + 2000ms;
  while (dds::Clock::now() < deadline &&
         dds::WaitTakeBound(*stage_state_, stage_from_, &st,
                            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now()))) {
    if (st.header().seq() > seen_seq && st.motion() != msg::MOTION_MOVING) {
      if (rest) *rest = dds::FromMsg(st.pose());
      return Ms(dds::Clock::now() - t0).count();
    }
  }
  return -1;
}

void DdsPositionIo::PublishStatus(const std::string& phase, uint32_t it, const IterationRecord& rec,
                                  const std::string& message) {
  status_->Write(StatusMsg(phase, it, rec, message, ++status_seq_));
}

Result<Acquired> DdsPositionIo::Acquire(const AcquireRequest& req) {
  AcquiredMsg m;
  Status s = Guard([&] { m = AcquireMsg(req.expected_pose, req.with_servo, req.with_tracker); });
  if (!s.ok()) return s;
  return ToAcquired(m, req.with_servo, req.with_tracker);
}

Result<Pose6> DdsPositionIo::MoveRelative(const Pose6& delta) {
  Pose6 p;
  Status s = Guard([&] { p = Move(msg::STAGE_MOVE_RELATIVE, delta); });
  if (!s.ok()) return s;
  return p;
}

// Continuous mode: one velocity command (renews the previous one).
Status DdsPositionIo::SendVelocity(const Twist6& twist, double watchdog_s) {
  return Guard([&] {
    msg::StageCommand c;
    c.kind(msg::STAGE_VELOCITY);
    c.twist(dds::ToMsgTwist(twist));
    c.timeout_s(watchdog_s);
    velocity_active_ = true;  // from the send on: a refusal may still follow a motion in force
    auto r = stage_->Call(c, 2s);
    if (!r.ok()) throw std::runtime_error("stage refused the velocity: " + r.status().ToString());
    if (r->phase() == msg::STAGE_REPLY_REFUSED || r->phase() == msg::STAGE_REPLY_ABORTED)
      throw std::runtime_error("stage refused the velocity: " + r->status().message());
  });
}

Result<Pose6> DdsPositionIo::StagePose() {
  Pose6 p;
  Status s = Guard([&] { p = LatestStagePose(); });
  if (!s.ok()) return s;
  return p;
}

StopReport DdsPositionIo::StopStage(const std::string& reason) {
  StopReport r;
  r.halt_ms = StopStageMs(reason, &r.rest);
  return r;
}

// SERVO_SET_LAW with an empty law: switches only the coarse alignment (and
// restarts the servo's state, as a run's in-plane stages start afresh).
Status DdsPositionIo::SetServoCoarse(bool on) {
  return Guard([&] {
    msg::ServoRequest sr;
    sr.kind(msg::SERVO_SET_LAW);
    sr.coarse(on);
    auto r = servo_->Call(sr, 10s);
    if (!r.ok()) throw std::runtime_error("servo refused the coarse setting: " + r.status().ToString());
  });
}

// The tracker's template: the central half of the taught goal view (ZNCC,
// rotation + translation warp); its pose estimates are relative to that
// frame's stage pose.
Status DdsPositionIo::StartTracking() {
  if (!desired_) return Failed("pose law: no taught frame for the tracker's template");
  return Guard([&] {
    msg::TrackerRequest tr;
    tr.track_method(msg::TRACK_METHOD_ZNCC);
    tr.track_warp(msg::TRACK_WARP_RIGID);
    tr.roi_x(desired_->width() / 4);
    tr.roi_y(desired_->height() / 4);
    tr.roi_width(desired_->width() / 2);
    tr.roi_height(desired_->height() / 2);
    tr.use_frame(true);
    tr.reference(*desired_);
    if (!tracker_state_->WaitForMatch(1, 10s)) throw std::runtime_error("tracker state not matched within 10 s");
    auto r = tracker_->Call(tr, 20s);
    if (!r.ok()) throw std::runtime_error("tracker refused the template: " + r.status().ToString());
  });
}

void DdsPositionIo::Publish(const LoopStatus& s) {
  const IterationRecord rec = s.record ? *s.record : IterationRecord{};
  PublishStatus(s.phase, static_cast<uint32_t>(s.iteration), rec, s.message);
  if (!s.message.empty()) spdlog::info("iteration {}: {}", s.iteration, s.message);
}

Status DdsPositionIo::Check() {
  return Guard([&] { check_(); });
}

double DdsPositionIo::NowS() { return SteadyNowS(); }

}  // namespace semvs::supervisor
