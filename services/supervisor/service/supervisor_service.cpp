// semvs-supervisor: composes the services into the hybrid 6-DoF positioning
// of thesis ch. 5 (the law is semvs::supervisor::HybridStep; this adapter
// moves data between it and the other services' topics).
//
// Serves rt/semvs/supervisor/request (SupervisorRequest → SupervisorReply):
//  - SUP_AUTOFOCUS, SUP_TEACH, SUP_POSITION, SUP_CALIBRATE: answered
//    REPLY_ACCEPTED at once (or REFUSED: busy, a required service missing),
//    then a final reply; AUTOFOCUS and CALIBRATE are forwarded to
//    semvs-autofocus and semvs-calibration;
//  - SUP_ABORT: stops the run in progress (stage stopped), reply OK.
// Publishes SupervisorStatus on rt/semvs/supervisor/status every iteration.
// Step mode: grab a frame (imaging) → the servo's twist and the dfd's G for
// that frame → HybridStep → relative stage move, wait until settled → again.
// Continuous mode: the same per frame, but the step becomes a stage velocity
// (aimed at frame pose + step from the stage's current pose, over one loop
// period; watchdog a few periods) and nothing waits for the stage; z is the
// frame's measured stage z. On every exit the stage gets a zero velocity and
// a stop.
// The servo's coarse alignment (request `coarse`) is switched on only once
// the law has left the depth stage (SERVO_SET_LAW then).
// A required service that disappears mid-run stops the stage; the reply names
// it and the time to halt. Every POSITION run writes a report (report/).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>
#include <set>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "report/report.h"
#include "report/retention.h"
#include "semvs/stage/motion.h"
#include "supervisor_options.h"
#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/supervisor/hybrid.h"

namespace semvs::supervisor {
namespace {

using namespace std::chrono_literals;
using Ms = std::chrono::duration<double, std::milli>;
namespace topics = dds::topics;



// What one acquisition brought back: the frame and both analyses of it.
struct Acquired {
  msg::Frame frame;
  msg::ServoOutput servo;
  msg::SharpnessEstimate dfd;
  msg::TrackerState tracker;          // pose law only
  double acquire_ms = 0, servo_ms = 0, dfd_ms = 0;
};

class RunAborted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SupervisorService : public dds::ManagedService {
 public:
  SupervisorService() : ManagedService("supervisor") {}

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    o_ = ReadOptions(config);
    auto& p = participant();
    health_ = std::make_unique<dds::HealthMonitor>(p);
    status_ = p.MakeWriter<msg::SupervisorStatus>(topics::kSupervisorStatus, dds::qos::kCommand);
    stage_stop_ = p.MakeWriter<msg::StageStop>(topics::kStageStop, dds::qos::kCommand);
    stage_ = std::make_unique<dds::Client<msg::StageCommand, msg::StageReply>>(p, topics::kStageCommand);
    grab_ = std::make_unique<dds::Client<msg::GrabRequest, msg::ColumnReply>>(p, topics::kImagingGrab);
    servo_ = std::make_unique<dds::Client<msg::ServoRequest, msg::ServoReply>>(p, topics::kServoRequest);
    autofocus_ = std::make_unique<dds::Client<msg::AutofocusRequest, msg::AutofocusReply>>(p, topics::kAutofocusRequest);
    tracker_ = std::make_unique<dds::Client<msg::TrackerRequest, msg::TrackerReply>>(p, topics::kTrackerRequest);
    tracker_state_ = p.MakeReader<msg::TrackerState>(topics::kTrackerState, dds::qos::kImageReliable);
    calibration_ =
        std::make_unique<dds::Client<msg::CalibrationRequest, msg::CalibrationReply>>(p, topics::kCalibrationRequest);
    column_state_ = p.MakeReader<msg::ColumnState>(topics::kImagingState, dds::qos::kState);
    frames_ = p.MakeReader<msg::Frame>(topics::kImagingFrame, dds::qos::kImageReliable);
    servo_out_ = p.MakeReader<msg::ServoOutput>(topics::kServoOutput, dds::qos::kImageReliable);
    dfd_out_ = p.MakeReader<msg::SharpnessEstimate>(topics::kDfdEstimate, dds::qos::kImageReliable);
    stage_state_ = p.MakeReader<msg::StageState>(topics::kStageState, dds::qos::kState);
    // Every blocking call of a run ends within ~0.1 s of a required service's
    // loss (its health liveliness, 1 s lease) or an abort, instead of waiting
    // out its timeout; not while the stage is being stopped (best effort).
    const auto check = [this] {
      if (!stopping_) Check();
    };
    stage_->SetWaitCheck(check);
    grab_->SetWaitCheck(check);
    servo_->SetWaitCheck(check);
    autofocus_->SetWaitCheck(check);
    tracker_->SetWaitCheck(check);
    calibration_->SetWaitCheck(check);
    server_ = std::make_unique<dds::Server<msg::SupervisorRequest, msg::SupervisorReply>>(
        p, dispatcher(), topics::kSupervisorRequest,
        [this](const msg::SupervisorRequest& req, msg::SupervisorReply* rep) { OnRequest(req, rep); });
    return Status::Ok();
  }

  void OnDeactivate() override {
    abort_ = true;
    if (worker_.joinable()) worker_.join();
  }
  void OnShutdown() override {
    server_.reset();
    frames_.reset();
    servo_out_.reset();
    dfd_out_.reset();
    stage_state_.reset();
    column_state_.reset();
    stage_.reset();
    grab_.reset();
    servo_.reset();
    autofocus_.reset();
    tracker_.reset();
    tracker_state_.reset();
    calibration_.reset();
    status_.reset();
    stage_stop_.reset();
    health_.reset();
  }

 private:
  void OnRequest(const msg::SupervisorRequest& req, msg::SupervisorReply* rep) {
    if (req.kind() == msg::SUP_ABORT) {
      SEMVS_THROW_UNLESS(busy_, "nothing to abort: no run in progress");
      abort_ = true;
      rep->status().message("abort requested");
      return;
    }
    SEMVS_THROW_UNLESS(!busy_, "busy: a run is in progress (abort it first)");
    if (req.kind() == msg::SUP_POSITION && !req.mode().empty()) {
      Mode m;
      SEMVS_THROW_UNLESS(ParseMode(req.mode(), &m), "mode must be step, continuous or empty, not '" << req.mode() << "'");
    }
    SEMVS_THROW_UNLESS(req.kind() != msg::SUP_POSITION || req.law().empty() || req.law() == "hybrid" ||
                           req.law() == "pose",
                       "law must be hybrid, pose or empty, not '" << req.law() << "'");
    if (worker_.joinable()) worker_.join();
    // Bring-up check, in the declared order. A service that just started may
    // not have been discovered yet: allow it a short discovery window.
    std::vector<std::string> need = o_.required;
    if (req.kind() == msg::SUP_AUTOFOCUS) need.push_back("autofocus");
    if (req.kind() == msg::SUP_CALIBRATE) need.push_back("calibration");
    if (req.kind() == msg::SUP_POSITION && req.law() == "pose") need.push_back("tracker");
    for (const auto& s : need)
      SEMVS_THROW_UNLESS(health_->WaitHealthy(s, 15s), "required service '" << s << "' is not running or not healthy");
    if (req.kind() == msg::SUP_POSITION) SEMVS_THROW_UNLESS(taught_, "no goal taught: send SUP_TEACH first");
    watched_ = need;  // the worker is joined: no run reads it now
    busy_ = true;
    abort_ = false;
    rep->status().code(msg::REPLY_ACCEPTED);
    worker_ = std::thread([this, req] {
      msg::SupervisorReply final = Execute(req);
      busy_ = false;
      dispatcher().Post([this, req, final] { server_->Reply(req, final); });
    });
  }

  msg::SupervisorReply Execute(const msg::SupervisorRequest& req) {
    msg::SupervisorReply rep;
    const auto t0 = dds::Clock::now();
    try {
      switch (req.kind()) {
        case msg::SUP_AUTOFOCUS: RunAutofocus(&rep); break;
        case msg::SUP_TEACH: RunTeach(&rep); break;
        case msg::SUP_POSITION: RunPosition(req, &rep); break;
        case msg::SUP_CALIBRATE: RunCalibrate(&rep); break;
        default: break;
      }
    } catch (const RunAborted& e) {
      const double halt_ms = StopStage(e.what());
      rep.status().code(msg::REPLY_CANCELLED);
      rep.status().message(std::string(e.what()) + "; " + HaltText(halt_ms));
    } catch (const std::exception& e) {
      const double halt_ms = StopStage(e.what());
      rep.status().code(msg::REPLY_ERROR);
      rep.status().message(std::string("fault: ") + e.what() + "; " + HaltText(halt_ms));
      PublishStatus("fault", 0, {}, 0, {}, rep.status().message());
    }
    rep.wall_s(std::chrono::duration<double>(dds::Clock::now() - t0).count());
    spdlog::info("{}", rep.status().message());
    return rep;
  }

  // Fails the run if a service it needs is gone or an abort was asked for.
  void Check() {
    if (abort_) throw RunAborted("aborted by request");
    for (const auto& s : watched_)
      if (!health_->IsHealthy(s)) throw std::runtime_error("required service '" + s + "' disappeared");
  }

  // Stops the stage at once: a zero velocity first when a continuous run was
  // streaming velocities (the stage ramps down and the watchdog is cleared),
  // then the stop topic (hard brake, whatever the stage is doing). Returns
  // the time until the stage reports it is not moving (ms), read only from a
  // state published after the stop was sent (never from one queued before
  // it: a dead stage must not look stopped), or −1 when none came within 2 s;
  // `rest` gets the pose it reported then.
  double StopStage(const std::string& reason, std::optional<Pose6>* rest = nullptr) {
    stopping_ = true;
    struct Clear {
      bool* flag;
      ~Clear() { *flag = false; }
    } clear{&stopping_};
    uint64_t seen_seq = 0;  // states already queued predate the stop
    {
      msg::StageState old;
      dds::SampleInfo info;
      while (stage_state_->TakeNext(&old, &info))
        if (info.valid_data) seen_seq = std::max<uint64_t>(seen_seq, old.header().seq());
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
           stage_state_->WaitTake(&st, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now()))) {
      if (st.header().seq() > seen_seq && st.motion() != msg::MOTION_MOVING) {
        if (rest) *rest = dds::FromMsg(st.pose());
        return Ms(dds::Clock::now() - t0).count();
      }
    }
    return -1;
  }

  static std::string HaltText(double halt_ms) {
    if (halt_ms < 0) return "stage stop sent, but no stage state after it within 2 s (stage lost?)";
    return "stage stopped in " + std::to_string(halt_ms) + " ms (its state after the stop)";
  }

  // The stage's pose now (its state topic: 100 Hz, keep last 1).
  Pose6 CurrentStagePose() {
    msg::StageState st;
    if (!stage_state_->WaitTake(&st, 2000ms)) throw std::runtime_error("no stage state within 2 s");
    return dds::FromMsg(st.pose());
  }

  // The latest stage pose without waiting for a new sample (at most one
  // state period, 10 ms, old), for the continuous loop.
  Pose6 LatestStagePose() {
    msg::StageState st;
    dds::SampleInfo info;
    while (stage_state_->TakeNext(&st, &info))
      if (info.valid_data) latest_stage_pose_ = dds::FromMsg(st.pose());
    if (!latest_stage_pose_) latest_stage_pose_ = CurrentStagePose();
    return *latest_stage_pose_;
  }

  template <typename T, typename Pred>
  bool WaitFor(dds::Reader<T>& r, T* out, Pred pred, std::chrono::milliseconds timeout) {
    const auto deadline = dds::Clock::now() + timeout;
    while (dds::Clock::now() < deadline) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
      if (!r.WaitTake(out, std::min<std::chrono::milliseconds>(left, 250ms))) {
        Check();
        continue;
      }
      if (pred(*out)) return true;
    }
    return false;
  }

  // `with_servo`: wait for the servo's output too (it publishes none before a desired image is set).
  // `with_tracker`: wait for the tracker's state of the frame too (pose law, template set).
  Acquired Acquire(const std::optional<Pose6>& expected_pose, bool with_servo = true, bool with_tracker = false) {
    const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(o_.frame_timeout_s * 1000));
    // A restarted service's output is volatile: wait until our readers match
    // its writers, or the first outputs it writes are lost to us.
    if (!frames_->WaitForMatch(1, timeout) || !dfd_out_->WaitForMatch(1, timeout) ||
        (with_servo && !servo_out_->WaitForMatch(1, timeout)))
      throw std::runtime_error("imaging, dfd or servo output not matched within " +
                               std::to_string(o_.frame_timeout_s) + " s");
    for (int attempt = 0; attempt < o_.grab_retries; ++attempt) {
      Check();
      Acquired a;
      const auto t0 = dds::Clock::now();
      msg::GrabRequest g;
      g.count(1);
      uint64_t id = 0;
      auto r = grab_->Call(g, timeout, &id);
      if (!r.ok()) throw std::runtime_error("imaging grab: " + r.status().ToString());
      if (!WaitFor(*frames_, &a.frame, [&](const msg::Frame& f) { return f.request_id() == id; }, timeout))
        throw std::runtime_error("no frame from imaging within " + std::to_string(o_.frame_timeout_s) + " s");
      const auto t1 = dds::Clock::now();
      const uint64_t seq = a.frame.header().seq();
      if (with_servo &&
          !WaitFor(*servo_out_, &a.servo, [&](const msg::ServoOutput& s) { return s.frame_seq() == seq; }, timeout))
        throw std::runtime_error("no servo output for frame " + std::to_string(seq));
      const auto t2 = dds::Clock::now();
      if (!WaitFor(*dfd_out_, &a.dfd, [&](const msg::SharpnessEstimate& s) { return s.frame_seq() == seq; }, timeout))
        throw std::runtime_error("no dfd estimate for frame " + std::to_string(seq));
      if (with_tracker &&
          !WaitFor(*tracker_state_, &a.tracker, [&](const msg::TrackerState& s) { return s.frame_seq() == seq; },
                   timeout))
        throw std::runtime_error("no tracker state for frame " + std::to_string(seq));
      const auto t3 = dds::Clock::now();
      a.acquire_ms = Ms(t1 - t0).count();
      a.servo_ms = Ms(t2 - t1).count();
      a.dfd_ms = Ms(t3 - t1).count();
      // In simulation, imaging follows the stage's published state; a frame
      // scanned before the settled state reached it is taken again.
      if (expected_pose && a.frame.stage_pose_known()) {
        const Pose6 fp = dds::FromMsg(a.frame.stage_pose());
        const Vector6d d = fp.AsVector() - expected_pose->AsVector();
        if (d.head<3>().norm() > 2e-3 || d.tail<3>().norm() > 2e-6) continue;
      }
      return a;
    }
    throw std::runtime_error("imaging kept delivering frames at a stale stage pose");
  }

  Pose6 MoveRelative(const Pose6& delta) { return Move(msg::STAGE_MOVE_RELATIVE, delta); }
  Pose6 MoveAbsolute(const Pose6& target) { return Move(msg::STAGE_MOVE_ABSOLUTE, target); }

  // A point-to-point move; returns once the stage reports it settled (DONE).
  Pose6 Move(msg::StageCommandKind kind, const Pose6& target) {
    msg::StageCommand c;
    c.kind(kind);
    c.target(dds::ToMsg(target));
    const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(o_.move_timeout_s * 1000));
    uint64_t id = 0;
    auto first = stage_->Call(c, 10s, &id);
    if (!first.ok()) throw std::runtime_error("stage refused the move: " + first.status().message());
    while (true) {
      if (first->phase() == msg::STAGE_REPLY_DONE) return dds::FromMsg(first->pose());
      if (first->phase() == msg::STAGE_REPLY_ABORTED || first->phase() == msg::STAGE_REPLY_REFUSED)
        throw std::runtime_error("stage move ended: " + first->status().message());
      first = stage_->WaitReply(id, timeout);
      if (!first.ok()) throw std::runtime_error("stage move: " + first.status().ToString());
    }
  }

  void PublishStatus(const std::string& phase, uint32_t it, const Pose6& err, double enorm,
                     const IterationRecord& rec, const std::string& message) {
    msg::SupervisorStatus s;
    s.header().stamp(dds::NowTime());
    s.header().seq(++status_seq_);
    s.phase(phase);
    s.iteration(it);
    s.error(dds::ToMsg(err));
    s.error_norm(enorm);
    s.acquire_ms(rec.acquire_ms);
    s.servo_ms(rec.servo_ms);
    s.dfd_ms(rec.dfd_ms);
    s.supervisor_ms(rec.supervisor_ms);
    s.frame_path_ms(rec.frame_path_ms);
    s.message(message);
    status_->Write(s);
  }

  void RunAutofocus(msg::SupervisorReply* rep) {
    PublishStatus("autofocus", 0, {}, 0, {}, "autofocus (" + o_.autofocus_method + ")");
    msg::AutofocusRequest req;
    req.method(o_.autofocus_method);
    uint64_t id = 0;
    auto r = autofocus_->Call(req, 10s, &id);
    if (!r.ok()) throw std::runtime_error("autofocus: " + r.status().ToString());
    while (r->status().code() == msg::REPLY_ACCEPTED) {
      Check();
      r = autofocus_->WaitReply(id, 120s);
      if (!r.ok()) throw std::runtime_error("autofocus: " + r.status().ToString());
    }
    rep->status().message("autofocus: WD " + std::to_string(r->working_distance_mm()) + " mm in " +
                          std::to_string(r->images()) + " images, confidence " + std::to_string(r->confidence()) +
                          (r->status().message().empty() ? "" : " (" + r->status().message() + ")"));
  }

  void RunTeach(msg::SupervisorReply* rep) {
    PublishStatus("teach", 0, {}, 0, {}, "recording the desired image");
    // The servo still has no (or an old) desired image: its output is not used here.
    Acquired a = Acquire(std::nullopt, /*with_servo=*/false);
    msg::ServoRequest sr;
    sr.kind(msg::SERVO_SET_DESIRED);
    sr.use_frame(true);
    sr.desired(a.frame);
    auto r = servo_->Call(sr, 20s);
    if (!r.ok()) throw std::runtime_error("servo refused the desired image: " + r.status().message());
    if (a.dfd.status() != msg::REPLY_OK && a.dfd.status() != msg::REPLY_ACCEPTED)
      throw std::runtime_error("no gradient on the desired image: " + a.dfd.message());
    desired_ = a.frame;
    g_desired_ = a.dfd.gradient_g();
    goal_truth_ = a.frame.stage_pose_known() ? std::optional<Pose6>(dds::FromMsg(a.frame.stage_pose())) : std::nullopt;
    g_peak_offset_um_ = 0;
    std::string peak_note;
    if (o_.teach_g_peak) {
      auto off = MeasureGPeak(DepthOfFieldUm(a.frame));
      if (off.ok()) {
        g_peak_offset_um_ = *off;
        peak_note = "; G peaks " + std::to_string(*off) + " um from the goal";
      } else {
        peak_note = "; G peak not measured (" + off.status().message() + "): z aims at the peak";
      }
    }
    taught_ = true;
    rep->status().message("taught: frame " + std::to_string(a.frame.header().seq()) + ", G* = " +
                          std::to_string(g_desired_) + peak_note);
  }

  // Eq. 1.2 with this frame's pixel size and working distance.
  double DepthOfFieldUm(const msg::Frame& f) const {
    return 2 * f.pixel_size_um() / (o_.aperture_radius_um / (f.working_distance_mm() * 1000));
  }

  // Teach-time G about the goal: z offsets −2h..2h (h = 0.15 DoF), two
  // frames each, then back to the goal; returns where G peaks relative to it.
  Result<double> MeasureGPeak(double dof_um) {
    PublishStatus("teach", 0, {}, 0, {}, "measuring G about the goal");
    const double h = 0.15 * dof_um;
    std::deque<ZSample> samples;
    double at = 0;  // z offset the stage is at, relative to the goal
    try {
      for (int i = -2; i <= 2; ++i) {
        Pose6 d;
        d.z_um = i * h - at;
        const Pose6 pose = MoveRelative(d);
        at = i * h;
        ZSample smp{at, 0, 0};
        for (int k = 0; k < 2; ++k) {
          Acquired a = Acquire(pose, /*with_servo=*/false);
          if (a.dfd.status() != msg::REPLY_OK) throw std::runtime_error("dfd: " + a.dfd.message());
          smp.g += a.dfd.gradient_g();
          ++smp.count;
        }
        smp.g /= smp.count;
        samples.push_back(smp);
      }
    } catch (const RunAborted&) {
      throw;
    } catch (const std::exception& e) {
      Check();  // a lost service or an abort fails the teach; only a G that cannot be measured is tolerated
      if (at != 0) {
        Pose6 back;
        back.z_um = -at;
        MoveRelative(back);
      }
      return Failed(e.what());
    }
    Pose6 back;
    back.z_um = -at;
    MoveRelative(back);
    return TeachGPeak(samples);
  }

  // The tracker's template: the central half of the taught goal view (ZNCC,
  // rotation + translation warp); its pose estimates are relative to that
  // frame's stage pose.
  void SetTrackerTemplate() {
    msg::TrackerRequest tr;
    tr.method("zncc");
    tr.warp("srt");
    tr.roi_x(desired_.width() / 4);
    tr.roi_y(desired_.height() / 4);
    tr.roi_width(desired_.width() / 2);
    tr.roi_height(desired_.height() / 2);
    tr.use_frame(true);
    tr.reference(desired_);
    if (!tracker_state_->WaitForMatch(1, 10s)) throw std::runtime_error("tracker state not matched within 10 s");
    auto r = tracker_->Call(tr, 20s);
    if (!r.ok()) throw std::runtime_error("tracker refused the template: " + r.status().ToString());
  }

  // SERVO_SET_LAW with an empty law: switches only the coarse alignment (and
  // restarts the servo's state, as a run's in-plane stages start afresh).
  void SetServoCoarse(bool on) {
    msg::ServoRequest sr;
    sr.kind(msg::SERVO_SET_LAW);
    sr.coarse(on);
    auto r = servo_->Call(sr, 10s);
    if (!r.ok()) throw std::runtime_error("servo refused the coarse setting: " + r.status().ToString());
  }

  // Continuous mode: one velocity command (renews the previous one).
  void SendVelocity(const Twist6& twist, double timeout_s) {
    msg::StageCommand c;
    c.kind(msg::STAGE_VELOCITY);
    c.twist(dds::ToMsgTwist(twist));
    c.timeout_s(timeout_s);
    velocity_active_ = true;  // from the send on: a refusal may still follow a motion in force
    auto r = stage_->Call(c, 2s);
    if (!r.ok()) throw std::runtime_error("stage refused the velocity: " + r.status().ToString());
    if (r->phase() == msg::STAGE_REPLY_REFUSED || r->phase() == msg::STAGE_REPLY_ABORTED)
      throw std::runtime_error("stage refused the velocity: " + r->status().message());
  }

  // The projection model of the running imaging scenario (its column state),
  // "" when imaging has published none (the calibration service's default).
  std::string ImagingModel() {
    msg::ColumnState st;
    dds::SampleInfo info;
    if (!column_) {
      if (column_state_->WaitTake(&st, 2000ms)) column_ = st;
    }
    while (column_state_->TakeNext(&st, &info))
      if (info.valid_data) column_ = st;
    if (!column_) return "";
    return column_->projection() == msg::PROJECTION_PERSPECTIVE ? "perspective" : "parallel";
  }

  // Forwards to semvs-calibration: it drives the stage through its rig pose
  // set (docs/calibration.md) and grabs from imaging. The model is the
  // running scenario's; the chessboard field is chosen by the calibration
  // service from its rig and the frames' pixel size. The stage is brought
  // back to where it was, so a taught goal and a following POSITION hold.
  void RunCalibrate(msg::SupervisorReply* rep) {
    const std::string model = ImagingModel();
    PublishStatus("calibrate", 0, {}, 0, {}, "calibrating (" + (model.empty() ? "default" : model) + " model)");
    const Pose6 start = CurrentStagePose();
    msg::CalibrationRequest cr;
    cr.model(model);
    uint64_t id = 0;
    Result<msg::CalibrationReply> r = calibration_->Call(cr, 20s, &id);
    const auto deadline = dds::Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(o_.calibration_timeout_s * 1000));
    while (r.ok() && r->status().code() == msg::REPLY_ACCEPTED) {
      do {
        Check();
        if (dds::Clock::now() > deadline)
          throw std::runtime_error("calibration: no result within " + std::to_string(o_.calibration_timeout_s) + " s");
        r = calibration_->WaitReply(id, 1000ms);
      } while (!r.ok() && r.status().code() == StatusCode::kTimeout);
    }
    const Pose6 back = MoveAbsolute(start);
    if (!r.ok()) throw std::runtime_error("calibration: " + r.status().ToString() + " (stage back at the start pose)");
    const msg::CalibrationResult& c = r->result();
    const bool parallel = c.model() == "parallel";
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "calibrated (%s model): p = %.6g x %.6g %s, rms %.3f px over %zu views, M %.6g; stage back at "
                  "the start pose (%s)",
                  c.model().c_str(), c.px(), c.py(), parallel ? "px/um" : "px (focal)", c.rms_px(),
                  c.view_rms_px().size(), c.magnification(), back.ToStringDegrees().c_str());
    rep->status().message(buf);
  }

  void RunPosition(const msg::SupervisorRequest& req, msg::SupervisorReply* rep) {
    const auto t0 = dds::Clock::now();
    Mode mode = o_.mode;
    if (!req.mode().empty()) ParseMode(req.mode(), &mode);  // checked when the request came in
    const bool continuous = mode == Mode::kContinuous;
    HybridOptions ho = o_.hybrid;
    if (req.max_iterations() > 0) ho.max_iterations = static_cast<int>(req.max_iterations());
    ho.depth_of_field_um = DepthOfFieldUm(desired_);
    ho.g_peak_offset_um = g_peak_offset_um_;
    if (std::string why; !ho.IsValid(&why))
      throw std::runtime_error("law options at this column (depth of field " + std::to_string(ho.depth_of_field_um) +
                               " um): " + why);
    // No coarse alignment while z is searched: the blurred image would mislead it.
    SetServoCoarse(false);
    std::optional<Pose6> pose;
    if (req.move_to_start()) {
      PublishStatus("move-to-start", 0, {}, 0, {}, "moving to the start offset");
      pose = MoveRelative(dds::FromMsg(req.start_offset()));
    }
    RunReport report;
    report.title = std::string("semvs hybrid 6-DoF positioning (") + ToString(mode) + " mode)";
    report.scenario = o_.scenario;
    report.thesis = ThesisFiguresFor(o_.scenario);
    {
      YAML::Emitter e;
      e << YAML::BeginMap << YAML::Key << "scenario" << YAML::Value << o_.scenario << YAML::Key << "mode"
        << YAML::Value << ToString(mode) << YAML::Key << "coarse" << YAML::Value << req.coarse() << YAML::Key
        << "max_iterations" << YAML::Value << ho.max_iterations << YAML::Key << "lambda" << YAML::Value << ho.lambda
        << YAML::Key << "lambda_z" << YAML::Value << ho.lambda_z << YAML::Key << "depth_of_field_um" << YAML::Value
        << ho.depth_of_field_um << YAML::Key << "z_refine_frames" << YAML::Value << ho.z_refine_frames << YAML::Key
        << "probe_step_um" << YAML::Value << ho.ProbeStepUm() << YAML::Key
        << "max_z_step_um" << YAML::Value << ho.MaxZStepUm() << YAML::Key << "coupling" << YAML::Value
        << ho.coupling << YAML::EndMap;
      report.config_yaml = e.c_str();
    }
    cv::Mat desired_img(static_cast<int>(desired_.height()), static_cast<int>(desired_.width()), CV_8UC1,
                        desired_.pixels().data());
    report.desired = desired_img.clone();
    HybridState hs;
    HybridCommand cmd;
    // Continuous mode: z at the run's first frame, and the loop period
    // (frame to frame, exponentially smoothed; the first iteration's own
    // duration until a second frame gives a measurement).
    double z_start_um = 0;
    double period_s = 0;
    std::optional<dds::Clock::time_point> last_frame_start;
    // Pose law (the second mode): x, y, θz from the tracker's pose estimate
    // instead of the photometric twist; the track starts on the taught goal
    // view once z is found and the coarse step (if any) is done, inside the
    // tracker's basin. z by gradient as in the hybrid law; tilt held.
    const bool pose_law = req.law() == "pose";
    if (pose_law && !goal_truth_) throw std::runtime_error("pose law: the taught frame carries no stage pose");
    bool tracking = false, coarse_passed = !req.coarse();
    int it = 0;
    for (; !cmd.done; ++it) {
      const auto frame_start = dds::Clock::now();
      if (pose_law && !tracking && hs.stage != Stage::kDepth && coarse_passed) {
        SetTrackerTemplate();
        tracking = true;
      }
      // Continuous: the stage moves under the beam; the frame's own pose is
      // what the law and the report use, so no stale-pose re-grab.
      Acquired a = Acquire(continuous ? std::nullopt : pose, true, tracking);
      const auto ts = dds::Clock::now();
      Observation obs;
      obs.g = a.dfd.gradient_g();
      obs.g_desired = g_desired_;
      obs.error_mean_abs = a.servo.error_norm();
      obs.intensity_valid = a.servo.status() == msg::REPLY_OK;
      obs.intensity_twist = dds::FromMsg(a.servo.twist());
      obs.period_s = 1.0;  // the servo's twist × 1 s is the step the law expects
      if (pose_law && hs.stage != Stage::kDepth) {
        const bool coarse_now = a.servo.message() == "coarse" && a.servo.status() == msg::REPLY_OK;
        if (!coarse_now) coarse_passed = true;
        if (tracking) {
          obs.intensity_valid = a.tracker.status() == msg::TRACK_OK;
          obs.intensity_twist = obs.intensity_valid
                                    ? PoseLawStep(dds::FromMsg(a.tracker.pose()), *goal_truth_, o_.pose_gain)
                                    : Twist6::Zero();
        } else if (!coarse_now) {
          obs.intensity_valid = false;  // the track starts next frame
          obs.intensity_twist.setZero();
        }
      }
      std::optional<Pose6> frame_pose;
      if (a.frame.stage_pose_known()) frame_pose = dds::FromMsg(a.frame.stage_pose());
      if (continuous) {
        if (!frame_pose) throw std::runtime_error("continuous mode needs frames that carry the stage pose");
        if (it == 0) z_start_um = frame_pose->z_um;
        obs.z_measured_um = frame_pose->z_um - z_start_um;
        if (last_frame_start) {
          const double measured = std::chrono::duration<double>(frame_start - *last_frame_start).count();
          period_s += 0.3 * (measured - period_s);
        }
        last_frame_start = frame_start;
      }
      const Stage stage_before = hs.stage;
      cmd = HybridStep(obs, hs, ho);
      hs = cmd.next;
      // The in-plane stages begin: the coarse alignment may run from now on.
      if (stage_before == Stage::kDepth && hs.stage != Stage::kDepth && !cmd.done) SetServoCoarse(req.coarse());
      IterationRecord rec;
      rec.iteration = it;
      rec.stage = ToString(stage_before);
      if (goal_truth_ && frame_pose) rec.error = Pose6::FromVector(frame_pose->AsVector() - goal_truth_->AsVector());
      rec.step = cmd.step;
      rec.error_mean_abs = obs.error_mean_abs;
      rec.g = obs.g;
      rec.g_desired = obs.g_desired;
      rec.condition_number = a.servo.condition_number();
      rec.acquire_ms = a.acquire_ms;
      rec.frame_path_ms = a.servo.frame_path_ms();
      rec.servo_ms = a.servo_ms;
      rec.dfd_ms = a.dfd_ms;
      rec.supervisor_ms = Ms(dds::Clock::now() - ts).count();
      cv::Mat cur(static_cast<int>(a.frame.height()), static_cast<int>(a.frame.width()), CV_8UC1,
                  a.frame.pixels().data());
      if (it == 0) report.initial = cur.clone();
      if (it == 0 || (it & (it - 1)) == 0 || cmd.done) {  // log-spaced: 0, 1, 2, 4, 8, ... and the last
        cv::Mat diff;
        cv::absdiff(cur, report.desired, diff);
        report.error_images.emplace_back(it, diff);
      }
      report.history.push_back(rec);
      PublishStatus(ToString(stage_before), static_cast<uint32_t>(it), rec.error, obs.error_mean_abs, rec, cmd.event);
      if (!cmd.event.empty()) spdlog::info("iteration {}: {}", it, cmd.event);
      if (cmd.done) break;
      // A coarse-alignment step is a one-shot relocation (often degrees and
      // tens of µm): executed as a point-to-point move in both modes. In
      // continuous mode a rate-limited velocity would not reach it before the
      // next frame's fine step replaced the target.
      const bool coarse_step = a.servo.message() == "coarse" && hs.stage != Stage::kDepth;
      if (!continuous || coarse_step) {
        if (continuous) StopStage("coarse step: point-to-point move");
        pose = MoveRelative(Pose6::FromVector(cmd.step));
        continue;
      }
      // Velocity = displacement / T. The velocity acts from about the next
      // frame on (that frame is scanned right after it is sent, and imaging
      // sees the stage through its 100 Hz state), so between frame k and
      // k+1 the stage still runs the velocity of frame k−1. With the plain
      // step / T that is one period of delay, e_{k+1} = e_k − λ e_{k−1}: the
      // depth stage's "go to z" steps (λ = 1) then oscillate undamped
      // (measured). Compensated: the displacement is aimed at frame pose +
      // step from where the stage is now, so the stage reaches each target
      // one frame later (a proportional law converges as (1 − λ) per two
      // frames).
      if (period_s <= 0) period_s = std::chrono::duration<double>(dds::Clock::now() - frame_start).count();
      Pose6 at = *frame_pose;
      Vector6d move = cmd.step;
      if (o_.latency_compensation) {
        at = LatestStagePose();
        move = frame_pose->AsVector() + cmd.step - at.AsVector();
      }
      Vector6d qdot = move / period_s;
      const double lin = qdot.head<3>().cwiseAbs().maxCoeff();
      const double ang = qdot.tail<3>().cwiseAbs().maxCoeff();
      const double scale =
          std::min({1.0, o_.max_speed_um_s / std::max(lin, 1e-12), o_.max_rate_deg_s * kDegToRad / std::max(ang, 1e-12)});
      qdot *= scale;
      SendVelocity(stage::TwistFromCoordRates(qdot, at.AsVector()),
                   std::clamp(o_.velocity_timeout_periods * period_s, 0.05, 5.0));
    }
    const bool converged = hs.stage == Stage::kConverged;
    std::string rest_note;
    Pose6 final_error = report.history.empty() ? Pose6{} : report.history.back().error;
    if (continuous) {
      // Done: the stage was still moving at the last velocity; bring it to
      // rest and report where it rests, not where the last frame saw it.
      std::optional<Pose6> rest;
      const double halt_ms = StopStage("continuous run ended", &rest);
      if (rest && goal_truth_) final_error = Pose6::FromVector(rest->AsVector() - goal_truth_->AsVector());
      char buf[160];
      std::snprintf(buf, sizeof buf, "; loop period %.0f ms, stage at rest %.0f ms after the last frame", period_s * 1e3,
                    halt_ms);
      rest_note = buf;
    }
    report.converged = converged;
    report.outcome = ToString(hs.stage);
    report.wall_s = std::chrono::duration<double>(dds::Clock::now() - t0).count();
    const std::string dir = NextRunDir(o_.report_dir);
    auto index = WriteReport(report, dir);
    for (const auto& gone : PruneReports(o_.report_dir, o_.retention))
      spdlog::info("supervisor: removed the old report {} (retention: {} runs, {} MB)", gone,
                   o_.retention.keep_runs, o_.retention.max_total_mb);
    rep->converged(converged);
    rep->iterations(static_cast<uint32_t>(report.history.size()));
    if (!report.history.empty()) rep->final_error(dds::ToMsg(final_error));
    rep->status().code(converged ? msg::REPLY_OK : msg::REPLY_ERROR);
    rep->status().message(std::string(ToString(hs.stage)) + " after " + std::to_string(report.history.size()) +
                          " iterations (" + ToString(mode) + " mode" + rest_note + "); report " +
                          (index.ok() ? *index : index.status().ToString()));
  }

  Options o_;
  bool stopping_ = false;  // StopStage runs: wait checks are off (worker thread)
  std::unique_ptr<dds::HealthMonitor> health_;
  std::unique_ptr<dds::Writer<msg::SupervisorStatus>> status_;
  std::unique_ptr<dds::Writer<msg::StageStop>> stage_stop_;
  std::unique_ptr<dds::Client<msg::StageCommand, msg::StageReply>> stage_;
  std::unique_ptr<dds::Client<msg::GrabRequest, msg::ColumnReply>> grab_;
  std::unique_ptr<dds::Client<msg::ServoRequest, msg::ServoReply>> servo_;
  std::unique_ptr<dds::Client<msg::AutofocusRequest, msg::AutofocusReply>> autofocus_;
  std::unique_ptr<dds::Client<msg::TrackerRequest, msg::TrackerReply>> tracker_;
  std::unique_ptr<dds::Reader<msg::TrackerState>> tracker_state_;
  std::unique_ptr<dds::Client<msg::CalibrationRequest, msg::CalibrationReply>> calibration_;
  std::unique_ptr<dds::Reader<msg::Frame>> frames_;
  std::unique_ptr<dds::Reader<msg::ServoOutput>> servo_out_;
  std::unique_ptr<dds::Reader<msg::SharpnessEstimate>> dfd_out_;
  std::unique_ptr<dds::Reader<msg::StageState>> stage_state_;
  std::unique_ptr<dds::Reader<msg::ColumnState>> column_state_;
  std::optional<msg::ColumnState> column_;  // the latest imaging column state seen
  std::unique_ptr<dds::Server<msg::SupervisorRequest, msg::SupervisorReply>> server_;
  std::thread worker_;
  std::atomic<bool> busy_{false}, abort_{false};
  std::vector<std::string> watched_;  // services the run in progress needs (set before it starts)
  bool velocity_active_ = false;      // a velocity command may be in force (worker thread only)
  std::optional<Pose6> latest_stage_pose_;  // continuous loop (worker thread only)
  bool taught_ = false;
  msg::Frame desired_;
  double g_desired_ = 0;
  double g_peak_offset_um_ = 0;       // measured at teach (MeasureGPeak)
  std::optional<Pose6> goal_truth_;
  uint64_t status_seq_ = 0;
};

}  // namespace
}  // namespace semvs::supervisor

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "supervisor", "semvs supervisor: the hybrid 6-DoF positioning pipeline",
                                 [] { return std::make_unique<semvs::supervisor::SupervisorService>(); });
}
