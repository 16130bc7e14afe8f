#include "semvs/bridges/gcs_hexapod.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include "semvs/bridges/gcs_protocol.h"
#include "semvs/stage/motion.h"

namespace semvs::bridges {

using stage::Coords;
using stage::CommandKind;
using stage::EventKind;

namespace {

GcsHexapodOptions Checked(const GcsHexapodOptions& o) {
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), "gcs options: " << why);
  return o;
}

double SteadyS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The VLS value that makes a straight-line step run at `rates` (um/s, rad/s):
// the controller moves linear axes at VLS mm/s and rotations at VLS deg/s.
double StepSpeed(const Coords& rates) {
  double v = 0;
  for (double r : ToControllerUnits(rates)) v = std::max(v, std::abs(r));
  return v;
}

}  // namespace

GcsHexapod::GcsHexapod(const GcsHexapodOptions& options, double now_s) : options_(Checked(options)) {
  const Status c = link_.Connect(options_.host, options_.port, options_.connect_timeout_s);
  if (!c.ok()) throw std::runtime_error("cannot connect to the GCS controller: " + c.message());
  link_up_ = true;
  Status s = Setup();
  if (s.ok()) s = Refresh(now_s);
  if (!s.ok()) {
    link_.Close();
    throw std::runtime_error("GCS controller set-up failed: " + s.message());
  }
  // Relative moves add to the controller's own target (MOV?), as they add to
  // the setpoint in the simulator.
  auto target = link_.Query(AxisList("MOV?", options_.axes), options_.reply_timeout_s);
  auto values = target.ok() ? ValuesOf(*target, options_.axes) : Result<std::vector<double>>(target.status());
  if (!values.ok()) throw std::runtime_error("GCS controller set-up failed: MOV?: " + values.status().message());
  setpoint_ = stage::Quantise(FromControllerUnits(*values), options_.stage);
  spdlog::info("gcs: connected to {}, pose {}", link_.peer(), stage::ToPose(q_).ToStringDegrees());
}

GcsHexapod::~GcsHexapod() {
  if (!link_.connected()) return;
  const Status s = SetCommand("HLT", true);
  if (!s.ok()) spdlog::error("gcs: HLT on exit failed: {}", s.message());
}

// A set command, then ERR?: ok when the controller took it (error 10 too when
// `stop_expected`). kRefused carries the controller's code and text; kFailed
// means the link failed.
Status GcsHexapod::SetCommand(const std::string& command, bool stop_expected) {
  Status s = link_.Send(command);
  if (!s.ok()) return s;
  auto err = link_.QueryError(options_.reply_timeout_s);
  if (!err.ok()) return err.status();
  if (*err == kErrNone || (stop_expected && *err == kErrStoppedByCommand)) return Status::Ok();
  const std::string mnemonic = command.substr(0, command.find(' '));
  return Refused(DescribeGcsError(*err) + " after " + mnemonic);
}

Status GcsHexapod::Setup() {
  Status s = SetCommand("HLT", true);  // whatever a previous client left moving
  if (!s.ok()) return s;
  auto ready = link_.Query(kReadyStatus, options_.reply_timeout_s);
  if (!ready.ok()) return ready.status();
  if (static_cast<unsigned char>((*ready)[0]) != kReadyByte)
    return Failed("controller not ready (#7 did not answer 0xB1)");
  auto servo = link_.Query(AxisList("SVO?", options_.axes), options_.reply_timeout_s);
  if (!servo.ok()) return servo.status();
  auto on = ValuesOf(*servo, options_.axes);
  if (!on.ok()) return on.status();
  if (std::count(on->begin(), on->end(), 0.0) > 0) {
    if (!options_.enable_servo) return Failed("servo off on some axes (SVO?) and enable_servo is false");
    s = SetCommand(AxisFlags("SVO", options_.axes, 1));
    if (!s.ok()) return s;
  }
  auto ref = link_.Query(AxisList("FRF?", options_.axes), options_.reply_timeout_s);
  if (!ref.ok()) return ref.status();
  auto referenced = ValuesOf(*ref, options_.axes);
  if (!referenced.ok()) return referenced.status();
  if (std::count(referenced->begin(), referenced->end(), 0.0) > 0) {
    if (!options_.reference_on_start)
      return Failed("the hexapod is not referenced (FRF?); reference it with the controller's tools, or set "
                    "gcs.reference_on_start: true to let the bridge run FRF (which moves the stage)");
    s = Reference();
    if (!s.ok()) return s;
  }
  if (options_.set_pivot) {
    const auto p = options_.stage.pivot_um * 1e-3;
    s = SetCommand(AxisCommand("SPI", options_.pivot_axes, {p.x(), p.y(), p.z()}));
    if (!s.ok()) return s;
  }
  return SetVelocity(options_.move_velocity);
}

// FRF, then #7 until ready, then FRF? must report every axis referenced.
Status GcsHexapod::Reference() {
  spdlog::warn("gcs: referencing the hexapod (FRF): the stage moves");
  Status s = SetCommand("FRF");
  if (!s.ok()) return s;
  const double deadline = SteadyS() + options_.reference_timeout_s;
  while (true) {
    auto ready = link_.Query(kReadyStatus, options_.reply_timeout_s);
    if (!ready.ok()) return ready.status();
    if (static_cast<unsigned char>((*ready)[0]) == kReadyByte) break;
    if (SteadyS() > deadline) {
      (void)SetCommand("HLT", true);
      return Failed("referencing (FRF) not finished within " + std::to_string(options_.reference_timeout_s) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // poll period of a slow hardware process
  }
  auto err = link_.QueryError(options_.reply_timeout_s);
  if (!err.ok()) return err.status();
  if (*err != kErrNone) return Failed("referencing failed: " + DescribeGcsError(*err));
  auto ref = link_.Query(AxisList("FRF?", options_.axes), options_.reply_timeout_s);
  if (!ref.ok()) return ref.status();
  auto referenced = ValuesOf(*ref, options_.axes);
  if (!referenced.ok()) return referenced.status();
  if (std::count(referenced->begin(), referenced->end(), 0.0) > 0) return Failed("FRF? still reports unreferenced axes");
  return Status::Ok();
}

Status GcsHexapod::SetVelocity(double velocity) {
  if (velocity == vls_) return Status::Ok();
  char line[64];
  std::snprintf(line, sizeof line, "VLS %.7f", velocity);
  const Status s = SetCommand(line);
  if (s.ok()) vls_ = velocity;
  return s;
}

Result<bool> GcsHexapod::Reachable(const Coords& target) {
  auto reply = link_.Query(AxisCommand("VMO?", options_.axes, ToControllerUnits(target)), options_.reply_timeout_s);
  if (!reply.ok()) return reply.status();
  auto v = ParseInt(*reply);
  if (!v.ok()) return Failed("bad VMO? reply: " + v.status().message());
  return *v == 1;
}

Status GcsHexapod::SendMove(const Coords& target, double velocity) {
  Status s = SetVelocity(velocity);
  if (!s.ok()) return s;
  return SetCommand(AxisCommand("MOV", options_.axes, ToControllerUnits(target)));
}

// #5, POS?, ERR?: the readings of one poll. kRefused = a controller error.
// The motion status is read before the position: a stage that comes to rest
// between the two replies is then reported at rest only with a position read
// after it stopped (the other order reported a stale pose as settled).
Status GcsHexapod::Refresh(double now_s) {
  auto status = link_.Query(kMotionStatus, options_.reply_timeout_s);
  if (!status.ok()) return status.status();
  auto mask = ParseHexMask(*status);
  if (!mask.ok()) return mask.status();
  auto pos = link_.Query(AxisList("POS?", options_.axes), options_.reply_timeout_s);
  if (!pos.ok()) return pos.status();
  auto values = ValuesOf(*pos, options_.axes);
  if (!values.ok()) return Failed("bad POS? reply: " + values.status().message());
  const Coords q = FromControllerUnits(*values);
  if (read_s_ >= 0 && now_s > read_s_ + 1e-4) qdot_ = (q - q_) / (now_s - read_s_);
  moving_mask_ = *mask;
  if (moving_mask_ == 0) qdot_.setZero();
  q_ = q;
  read_s_ = now_s;
  next_poll_s_ = now_s + 1.0 / options_.poll_hz;
  auto err = link_.QueryError(options_.reply_timeout_s);
  if (!err.ok()) return err.status();
  if (*err == kErrStoppedByCommand && mode_ != Mode::kHalting && active_.id != 0) {
    End(EventKind::kAborted, "controller: " + DescribeGcsError(*err) + " (stopped by another client?)");
    velocity_.reset();
    mode_ = Mode::kHalting;
    halt_started_s_ = now_s;
  } else if (*err != kErrNone && *err != kErrStoppedByCommand) {
    return Refused(DescribeGcsError(*err));
  }
  return Status::Ok();
}

stage::MotionState GcsHexapod::ModelState(double now_s) const {
  stage::MotionState s;
  s.time_s = now_s;
  s.q = q_;
  s.qdot = qdot_;
  s.setpoint = setpoint_;
  s.segment = mode_ == Mode::kFault ? stage::Segment::kFault
              : moving_mask_ != 0  ? stage::Segment::kCruise
                                   : stage::Segment::kIdle;
  s.fault = fault_;
  s.last_command_id = last_command_id_;
  return s;
}

Status GcsHexapod::Execute(const stage::Command& cmd, double now_s) {
  if (cmd.kind == CommandKind::kStop) {  // never refused
    Stop("stop command " + std::to_string(cmd.id), now_s);
    active_ = {cmd.id, cmd.requester, cmd.kind};
    last_command_id_ = cmd.id;
    if (mode_ != Mode::kHalting) End(EventKind::kAborted, "stop: the controller is not connected (" + fault_ + ")");
    return Status::Ok();
  }
  if (!link_up_) return Refused("stage in fault (" + fault_ + "); the controller is not connected");
  const stage::MotionState s = ModelState(now_s);
  const Status valid = stage::Validate(cmd, s, options_.stage);
  if (!valid.ok()) return valid;
  const Status st = cmd.kind == CommandKind::kVelocity ? StartVelocity(cmd, s, now_s) : StartMove(cmd, s, now_s);
  if (!st.ok()) {
    if (!link_.connected()) LinkLost(st.message(), now_s);
    return st.code() == StatusCode::kRefused ? st : Refused(st.message());
  }
  last_command_id_ = cmd.id;
  return Status::Ok();
}

void GcsHexapod::Supersede(const stage::Command& cmd) {
  if (active_.id != 0 && active_.id != cmd.id)
    End(EventKind::kAborted, "superseded by command " + std::to_string(cmd.id) + " (" + ToString(cmd.kind) + ")");
}

Status GcsHexapod::StartMove(const stage::Command& cmd, const stage::MotionState& s, double now_s) {
  const Coords target = stage::MoveTarget(cmd, s, options_.stage);
  auto reachable = Reachable(target);
  if (!reachable.ok()) return reachable.status();
  if (!*reachable)
    return Refused("controller reports the target unreachable (VMO? = 0): " + stage::ToPose(target).ToStringDegrees() +
                   " lies outside the hexapod's workspace");
  const Status sent = SendMove(target, options_.move_velocity);
  if (!sent.ok()) return sent;
  Supersede(cmd);
  velocity_.reset();
  active_ = {cmd.id, cmd.requester, cmd.kind};
  mode_ = Mode::kMove;
  setpoint_ = target;
  off_target_since_s_.reset();
  moving_mask_ = ~0u;  // moving until a poll says otherwise
  next_poll_s_ = 0;
  return Status::Ok();
}

Status GcsHexapod::StartVelocity(const stage::Command& cmd, const stage::MotionState& s, double now_s) {
  const Coords rates = stage::CoordRatesFromTwist(cmd.twist, s.q);
  if (rates.cwiseAbs().maxCoeff() == 0) {  // a zero twist: come to rest, DONE when at rest
    Supersede(cmd);
    velocity_.reset();
    const Status h = SetCommand("HLT", true);
    if (!h.ok()) return h;
    active_ = {cmd.id, cmd.requester, cmd.kind};
    mode_ = Mode::kHalting;
    halt_started_s_ = now_s;
    stp_sent_ = false;
    return Status::Ok();
  }
  VelocityPath path;
  // A renewal continues from where the commanded path is now; a new motion starts at the measured pose.
  path.origin = velocity_ ? velocity_->At(std::min(now_s, velocity_->deadline_s)) : q_;
  path.rates = rates;
  path.t0_s = now_s;
  path.deadline_s = now_s + cmd.timeout_s;
  path.timeout_s = cmd.timeout_s;
  auto reachable = Reachable(path.At(path.deadline_s));
  if (!reachable.ok()) return reachable.status();
  if (!*reachable)
    return Refused("controller reports the end of the velocity envelope unreachable (VMO? = 0): " +
                   stage::ToPose(path.At(path.deadline_s)).ToStringDegrees());
  // A renewal (velocity after velocity) ends its predecessor without an event (docs/stage.md).
  if (!(active_.id != 0 && active_.kind == CommandKind::kVelocity && mode_ == Mode::kVelocity)) Supersede(cmd);
  velocity_ = path;
  active_ = {cmd.id, cmd.requester, cmd.kind};
  mode_ = Mode::kVelocity;
  StepVelocity(now_s);
  return Status::Ok();
}

// One velocity step: the watchdog first, then a MOV to the commanded path
// velocity_lead_s ahead (never past the deadline), checked by VMO?.
void GcsHexapod::StepVelocity(double now_s) {
  if (!velocity_ || mode_ != Mode::kVelocity) return;
  if (now_s >= velocity_->deadline_s) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "watchdog: velocity command %llu not renewed within %.6g s",
                  static_cast<unsigned long long>(active_.id), velocity_->timeout_s);
    Halt(buf, now_s);
    return;
  }
  const Coords target = velocity_->At(std::min(now_s + options_.velocity_lead_s, velocity_->deadline_s));
  auto reachable = Reachable(target);
  if (!reachable.ok()) return LinkOrFault(reachable.status(), now_s);
  if (!*reachable) return Halt("controller reports the next velocity step unreachable (VMO? = 0)", now_s);
  const Status s = SendMove(target, StepSpeed(velocity_->rates));
  if (s.code() == StatusCode::kRefused) return Halt("controller refused a velocity step: " + s.message(), now_s);
  if (!s.ok()) return LinkOrFault(s, now_s);
  setpoint_ = q_;
  moving_mask_ = ~0u;
}

// Aborts the active command (if any) with `reason` and sends HLT.
void GcsHexapod::Halt(const std::string& reason, double now_s) {
  if (active_.id != 0) End(EventKind::kAborted, reason);
  velocity_.reset();
  if (mode_ != Mode::kFault) mode_ = Mode::kHalting;
  halt_started_s_ = now_s;
  stp_sent_ = false;
  if (!link_.connected()) return;
  const Status s = SetCommand("HLT", true);
  if (!s.ok()) LinkOrFault(s, now_s);
}

void GcsHexapod::Stop(const std::string& reason, double now_s) {
  if (!link_up_) {  // cannot acknowledge a fault without a controller
    if (active_.id != 0) End(EventKind::kAborted, "stop: " + reason);
    return;
  }
  const bool acknowledging = mode_ == Mode::kFault;
  Halt("stop: " + reason, now_s);
  if (acknowledging && link_.connected() && mode_ == Mode::kFault) {
    spdlog::info("gcs: fault acknowledged by a stop: {}", fault_);
    fault_.clear();
    mode_ = Mode::kHalting;
  }
}

void GcsHexapod::End(EventKind kind, const std::string& reason) {
  stage::CommandEvent e;
  e.command_id = active_.id;
  e.requester = active_.requester;
  e.kind = kind;
  e.pose = stage::ToPose(stage::Quantise(q_, options_.stage));
  e.reason = reason;
  events_.push_back(std::move(e));
  active_ = {};
}

void GcsHexapod::LinkOrFault(const Status& s, double now_s) {
  if (!link_.connected())
    LinkLost(s.message(), now_s);
  else
    EnterFault(s.message(), now_s);
}

void GcsHexapod::LinkLost(const std::string& why, double now_s) {
  link_.Close();
  link_up_ = false;
  reconnecting_ = false;
  next_reconnect_s_ = now_s;  // try at once, then every reconnect_interval_s
  spdlog::error("gcs: connection to the controller lost: {}", why);
  EnterFault("connection to the controller lost (" + why + ")", now_s);
}

void GcsHexapod::EnterFault(const std::string& why, double now_s) {
  if (active_.id != 0) End(EventKind::kAborted, "fault: " + why);
  velocity_.reset();
  const bool first = mode_ != Mode::kFault;
  mode_ = Mode::kFault;
  if (first) fault_ = why;
  halt_started_s_ = now_s;
  if (link_.connected()) {
    const Status s = SetCommand("HLT", true);
    if (!s.ok() && !link_.connected()) LinkLost(s.message(), now_s);
  }
  if (first) spdlog::error("gcs: fault: {}", fault_);
}

// Reconnection without blocking: start a connect, finish it on a later Poll;
// on success HLT first, clear the error, keep the fault until a stop.
void GcsHexapod::TryReconnect(double now_s) {
  if (!reconnecting_) {
    if (now_s < next_reconnect_s_) return;
    next_reconnect_s_ = now_s + options_.reconnect_interval_s;
    reconnect_started_s_ = now_s;
    reconnecting_ = link_.StartConnect(options_.host, options_.port).ok();
    if (!reconnecting_) return;
  }
  const Status c = link_.PollConnect();
  if (c.code() == StatusCode::kTimeout) {
    if (now_s - reconnect_started_s_ > options_.connect_timeout_s) {
      link_.Close();
      reconnecting_ = false;
    }
    return;
  }
  reconnecting_ = false;
  if (!c.ok()) return;
  Status s = SetCommand("HLT", true);
  if (s.ok()) s = Refresh(now_s);
  if (!s.ok() && !link_.connected()) return;  // lost again: retry later
  link_up_ = true;
  vls_ = -1;  // the controller may have restarted: send VLS again before a move
  fault_ += "; reconnected and halted (HLT): send a stop to acknowledge";
  spdlog::warn("gcs: reconnected to {}; stage halted, fault kept until a stop", link_.peer());
}

void GcsHexapod::Progress(double now_s) {
  if (mode_ == Mode::kMove && moving_mask_ == 0) return FinishMove(now_s);
  if (mode_ == Mode::kVelocity) return StepVelocity(now_s);
  if (mode_ != Mode::kHalting) return;
  if (moving_mask_ == 0) {
    setpoint_ = q_;
    mode_ = Mode::kIdle;
    if (active_.id != 0) End(EventKind::kDone, "at rest");
  } else if (!stp_sent_ && now_s - halt_started_s_ > options_.halt_timeout_s) {
    spdlog::error("gcs: still moving {:.2f} s after HLT: STP", now_s - halt_started_s_);
    stp_sent_ = true;
    const Status s = SetCommand("STP", true);
    if (!s.ok()) LinkOrFault(s, now_s);
  }
}

// No axis moving: DONE once ONT? reports every axis on target; a move that
// stays off target for halt_timeout_s is aborted.
void GcsHexapod::FinishMove(double now_s) {
  auto reply = link_.Query(AxisList("ONT?", options_.axes), options_.reply_timeout_s);
  if (!reply.ok()) return LinkOrFault(reply.status(), now_s);
  auto on = ValuesOf(*reply, options_.axes);
  if (!on.ok()) return EnterFault("bad ONT? reply: " + on.status().message(), now_s);
  if (std::count(on->begin(), on->end(), 0.0) == 0) {
    mode_ = Mode::kIdle;
    End(EventKind::kDone, "on target");
    return;
  }
  if (!off_target_since_s_) off_target_since_s_ = now_s;
  if (now_s - *off_target_since_s_ > options_.halt_timeout_s) {
    setpoint_ = q_;
    mode_ = Mode::kIdle;
    End(EventKind::kAborted, "motion ended off target (ONT? reports an axis not on target)");
  }
}

stage::StageReport GcsHexapod::Poll(double now_s) {
  if (!link_up_) {
    TryReconnect(now_s);
  } else if (now_s >= next_poll_s_ || mode_ == Mode::kVelocity) {
    const Status s = Refresh(now_s);
    if (s.code() == StatusCode::kRefused)
      EnterFault(s.message(), now_s);
    else if (!s.ok())
      LinkOrFault(s, now_s);
    else
      Progress(now_s);
  }
  stage::StageReport report;
  report.status = Report(now_s);
  report.events = std::move(events_);
  events_.clear();
  return report;
}

stage::StageStatus GcsHexapod::Report(double now_s) const {
  stage::StageStatus st;
  st.time_s = now_s;
  st.pose = stage::ToPose(stage::Quantise(q_, options_.stage));
  st.velocity = stage::TwistFromCoordRates(qdot_, q_);
  st.last_command_id = last_command_id_;
  if (mode_ == Mode::kFault) {
    st.motion = stage::MotionPhase::kFault;
    st.fault = fault_;
    st.velocity.setZero();
  } else if (moving_mask_ != 0) {
    st.motion = stage::MotionPhase::kMoving;
  } else if (mode_ == Mode::kMove) {
    st.motion = stage::MotionPhase::kSettling;
  } else {
    st.motion = stage::MotionPhase::kSettled;
  }
  return st;
}

}  // namespace semvs::bridges
