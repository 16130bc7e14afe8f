#include "semvs/stage/motion.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace semvs::stage {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// "7000 um" or "0.15708 rad (9 deg)": reasons name values in the units a user reads.
std::string FormatValue(int axis, double v) {
  char buf[96];
  if (IsLinearAxis(axis))
    std::snprintf(buf, sizeof buf, "%.10g um", v);
  else
    std::snprintf(buf, sizeof buf, "%.8g rad (%.6g deg)", v, v * kRadToDeg);
  return buf;
}

std::string FormatRate(int axis, double v) {
  char buf[96];
  if (IsLinearAxis(axis))
    std::snprintf(buf, sizeof buf, "%.8g um/s", v);
  else
    std::snprintf(buf, sizeof buf, "%.8g rad/s (%.6g deg/s)", v, v * kRadToDeg);
  return buf;
}

std::string FormatRange(int axis, const Range& r) {
  return "[" + FormatValue(axis, r.min) + ", " + FormatValue(axis, r.max) + "]";
}

const char* RateName(int axis) {
  static const char* kNames[kNumAxes] = {"x rate", "y rate", "z rate", "rx rate", "ry rate", "rz rate"};
  return kNames[axis];
}

const char* TwistName(int axis) {
  static const char* kNames[kNumAxes] = {"vx_um_s", "vy_um_s", "vz_um_s", "wx_rad_s", "wy_rad_s", "wz_rad_s"};
  return kNames[axis];
}

Coords AccelVector(const Limits& limits) {
  Coords a;
  for (int i = 0; i < kNumAxes; ++i) a[i] = limits.MaxAccel(i);
  return a;
}

Coords BrakeVector(const Limits& limits) {
  Coords a;
  for (int i = 0; i < kNumAxes; ++i) a[i] = limits.BrakeAccel(i);
  return a;
}

Eigen::Matrix3d AngleRateMap(const Coords& q) {
  const double sb = std::sin(q[4]), cb = std::cos(q[4]);
  const double sc = std::sin(q[5]), cc = std::cos(q[5]);
  Eigen::Matrix3d E;
  E << cc * cb, -sc, 0,  //
      sc * cb, cc, 0,    //
      -sb, 0, 1;
  return E;
}

CommandEvent MakeEvent(const ActiveCommand& cmd, EventKind kind, const MotionState& s,
                       const StageOptions& options, std::string reason) {
  CommandEvent e;
  e.command_id = cmd.id;
  e.requester = cmd.requester;
  e.kind = kind;
  e.pose = ToPose(Quantise(s.q, options));
  e.reason = std::move(reason);
  return e;
}

void StartSegment(MotionState* s, Segment segment) {
  s->segment = segment;
  s->segment_start_s = s->time_s;
  s->segment_q0 = s->q;
  s->segment_v0 = s->qdot;
}

void StartLine(MotionState* s, const Coords& goal, const Limits& limits) {
  s->qdot.setZero();
  StartSegment(s, Segment::kLine);
  s->line = PlanLine(s->q, goal, limits);
}

void StartRamp(MotionState* s, const Coords& v1, const Coords& accel) {
  StartSegment(s, Segment::kRamp);
  s->ramp_v1 = v1;
  s->ramp_duration_s = RampDuration(s->qdot, v1, accel);
}

void StartSettle(MotionState* s) {
  s->qdot.setZero();
  StartSegment(s, Segment::kSettle);
}

double SegmentEnd(const MotionState& s, const StageOptions& options) {
  switch (s.segment) {
    case Segment::kLine: return s.segment_start_s + s.line.duration_s;
    case Segment::kRamp: return s.segment_start_s + s.ramp_duration_s;
    case Segment::kSettle: return s.segment_start_s + options.settle_time_s;
    case Segment::kIdle:
    case Segment::kCruise:
    case Segment::kFault: return kInf;
  }
  return kInf;
}

// Closed-form position and rates of the current segment at absolute time t.
void EvaluateAt(MotionState* s, double t_s) {
  const double tau = std::max(0.0, t_s - s->segment_start_s);
  switch (s->segment) {
    case Segment::kLine:
      s->q = s->line.PositionAt(tau);
      s->qdot = s->line.RateAt(tau);
      break;
    case Segment::kRamp: {
      const double T = s->ramp_duration_s;
      const double tc = std::min(tau, T);
      const Coords a = T > 0 ? Coords((s->ramp_v1 - s->segment_v0) / T) : Coords::Zero();
      s->q = s->segment_q0 + s->segment_v0 * tc + 0.5 * a * tc * tc + s->ramp_v1 * (tau - tc);
      s->qdot = tau >= T ? s->ramp_v1 : Coords(s->segment_v0 + a * tc);
      break;
    }
    case Segment::kCruise:
      s->q = s->segment_q0 + s->segment_v0 * tau;
      s->qdot = s->segment_v0;
      break;
    case Segment::kSettle:
    case Segment::kIdle:
    case Segment::kFault:
      s->qdot.setZero();
      break;
  }
  s->time_s = t_s;
}

void EnterFault(MotionState* s, const StageOptions& options, const std::string& reason,
                std::vector<CommandEvent>* events) {
  if (s->active.id != 0) events->push_back(MakeEvent(s->active, EventKind::kAborted, *s, options, "fault: " + reason));
  s->active = {};
  s->deadline_s.reset();
  s->pending_goal.reset();
  s->qdot.setZero();
  s->fault = reason;
  s->setpoint = s->q;
  StartSegment(s, Segment::kFault);
}

// Belt and braces: Validate() makes this unreachable; if the model ever left
// travel anyway the stage halts in fault rather than carrying on.
bool CheckTravel(MotionState* s, const StageOptions& options, std::vector<CommandEvent>* events) {
  for (int i = 0; i < kNumAxes; ++i) {
    const Range& r = options.limits.travel[i];
    const double tol = options.Resolution(i);
    if (s->q[i] < r.min - tol || s->q[i] > r.max + tol) {
      EnterFault(s, options,
                 std::string("travel exceeded: ") + AxisName(i) + " at " + FormatValue(i, s->q[i]) +
                     " outside " + FormatRange(i, r),
                 events);
      return false;
    }
  }
  return true;
}

void OnWatchdog(MotionState* s, const StageOptions& options, std::vector<CommandEvent>* events) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "watchdog: velocity command %llu not renewed within %.6g s",
                static_cast<unsigned long long>(s->active.id), s->velocity_timeout_s);
  if (s->active.id != 0) events->push_back(MakeEvent(s->active, EventKind::kAborted, *s, options, buf));
  s->active = {};
  s->deadline_s.reset();
  StartRamp(s, Coords::Zero(), BrakeVector(options.limits));
}

void OnSegmentEnd(MotionState* s, const StageOptions& options, std::vector<CommandEvent>* events) {
  switch (s->segment) {
    case Segment::kLine:
      s->q = s->line.goal;
      StartSettle(s);
      break;
    case Segment::kRamp:
      s->qdot = s->ramp_v1;
      if (!s->ramp_v1.isZero(0.0)) {
        StartSegment(s, Segment::kCruise);
        break;
      }
      // At rest: the controller holds the nearest encoder count.
      s->q = Quantise(s->q, options);
      s->deadline_s.reset();
      if (s->pending_goal) {
        const Coords goal = *s->pending_goal;
        s->pending_goal.reset();
        StartLine(s, goal, options.limits);
      } else {
        s->setpoint = s->q;
        StartSettle(s);
      }
      break;
    case Segment::kSettle:
      StartSegment(s, Segment::kIdle);
      if (s->active.id != 0) events->push_back(MakeEvent(s->active, EventKind::kDone, *s, options, "settled"));
      s->active = {};
      break;
    case Segment::kIdle:
    case Segment::kCruise:
    case Segment::kFault:
      break;
  }
}

}  // namespace

Coords ToCoords(const Pose6& p) { return p.AsVector(); }
Pose6 ToPose(const Coords& q) { return Pose6::FromVector(q); }

Coords Quantise(const Coords& q, const StageOptions& options) {
  Coords out;
  for (int i = 0; i < kNumAxes; ++i) {
    const double r = options.Resolution(i);
    out[i] = std::round(q[i] / r) * r;
  }
  return out;
}

Coords CoordRatesFromTwist(const Twist6& twist, const Coords& q) {
  Coords qdot;
  qdot.head<3>() = twist.head<3>();
  qdot.tail<3>() = AngleRateMap(q).partialPivLu().solve(Eigen::Vector3d(twist.tail<3>()));
  return qdot;
}

Twist6 TwistFromCoordRates(const Coords& qdot, const Coords& q) {
  Twist6 twist;
  twist.head<3>() = qdot.head<3>();
  twist.tail<3>() = AngleRateMap(q) * qdot.tail<3>();
  return twist;
}

Eigen::Isometry3d PlateTransform(const Pose6& pose, const Eigen::Vector3d& pivot_um) {
  const Eigen::Isometry3d R = Pose6{0, 0, 0, pose.rx_rad, pose.ry_rad, pose.rz_rad}.ToIsometry();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(pose.x_um, pose.y_um, pose.z_um) + pivot_um;
  return T * R * Eigen::Translation3d(-pivot_um);
}

double LineProfile::PathAt(double t_s) const {
  if (duration_s <= 0 || t_s >= duration_s) return 1.0;
  if (t_s <= 0) return 0.0;
  if (t_s < t_accel_s) return 0.5 * path_accel_1_s2 * t_s * t_s;
  if (t_s < t_accel_s + t_cruise_s)
    return 0.5 * path_accel_1_s2 * t_accel_s * t_accel_s + peak_rate_1_s * (t_s - t_accel_s);
  const double td = duration_s - t_s;
  return 1.0 - 0.5 * path_accel_1_s2 * td * td;
}

double LineProfile::PathRateAt(double t_s) const {
  if (duration_s <= 0 || t_s <= 0 || t_s >= duration_s) return 0.0;
  if (t_s < t_accel_s) return path_accel_1_s2 * t_s;
  if (t_s < t_accel_s + t_cruise_s) return peak_rate_1_s;
  return path_accel_1_s2 * (duration_s - t_s);
}

LineProfile PlanLine(const Coords& start, const Coords& goal, const Limits& limits) {
  LineProfile p;
  p.start = start;
  p.goal = goal;
  const Coords d = goal - start;
  double rate = kInf, accel = kInf;
  for (int i = 0; i < kNumAxes; ++i) {
    const double di = std::abs(d[i]);
    if (di == 0) continue;
    rate = std::min(rate, limits.MaxSpeed(i) / di);
    accel = std::min(accel, limits.MaxAccel(i) / di);
  }
  if (!std::isfinite(rate)) return p;  // zero-length move: duration 0
  p.path_accel_1_s2 = accel;
  if (rate * rate / accel >= 1.0) {
    // Triangle: half the path accelerating, 0.5 a t^2 = 0.5.
    p.t_accel_s = std::sqrt(1.0 / accel);
    p.peak_rate_1_s = accel * p.t_accel_s;
    p.t_cruise_s = 0;
  } else {
    p.t_accel_s = rate / accel;
    p.peak_rate_1_s = rate;
    p.t_cruise_s = 1.0 / rate - p.t_accel_s;
  }
  p.duration_s = 2 * p.t_accel_s + p.t_cruise_s;
  return p;
}

double RampDuration(const Coords& v0, const Coords& v1, const Coords& accel) {
  double T = 0;
  for (int i = 0; i < kNumAxes; ++i) T = std::max(T, std::abs(v1[i] - v0[i]) / accel[i]);
  return T;
}

const char* ToString(Segment segment) {
  switch (segment) {
    case Segment::kIdle: return "idle";
    case Segment::kLine: return "line";
    case Segment::kRamp: return "ramp";
    case Segment::kCruise: return "cruise";
    case Segment::kSettle: return "settle";
    case Segment::kFault: return "fault";
  }
  return "?";
}

MotionPhase MotionState::Phase() const {
  switch (segment) {
    case Segment::kIdle: return MotionPhase::kSettled;
    case Segment::kLine:
    case Segment::kRamp:
    case Segment::kCruise: return MotionPhase::kMoving;
    case Segment::kSettle: return MotionPhase::kSettling;
    case Segment::kFault: return MotionPhase::kFault;
  }
  return MotionPhase::kFault;
}

MotionState InitialState(const StageOptions& options, double time_s) {
  MotionState s;
  s.time_s = time_s;
  s.q = Quantise(ToCoords(options.initial_pose), options);
  s.setpoint = s.q;
  StartSegment(&s, Segment::kIdle);
  return s;
}

StageStatus StatusOf(const MotionState& state, const StageOptions& options) {
  StageStatus st;
  st.time_s = state.time_s;
  st.pose = ToPose(Quantise(state.q, options));
  st.velocity = TwistFromCoordRates(state.qdot, state.q);
  st.motion = state.Phase();
  st.last_command_id = state.last_command_id;
  st.fault = state.fault;
  return st;
}

Coords BrakeRestPoint(const MotionState& state, const Limits& limits) {
  // Synchronised linear deceleration over T: each axis travels qdot_i T / 2.
  const double T = RampDuration(state.qdot, Coords::Zero(), BrakeVector(limits));
  return state.q + 0.5 * T * state.qdot;
}

Coords RelativeReference(const MotionState& state, const StageOptions& options) {
  return state.deadline_s ? Quantise(BrakeRestPoint(state, options.limits), options) : state.setpoint;
}

Coords MoveTarget(const Command& cmd, const MotionState& state, const StageOptions& options) {
  if (cmd.kind == CommandKind::kMoveAbsolute) return Quantise(ToCoords(cmd.target), options);
  return Quantise(RelativeReference(state, options) + ToCoords(cmd.target), options);
}

Status Validate(const Command& cmd, const MotionState& state, const StageOptions& options) {
  const Limits& L = options.limits;
  if (cmd.kind == CommandKind::kStop) return Status::Ok();
  if (state.segment == Segment::kFault)
    return Refused("stage in fault (" + state.fault + "); send a stop to acknowledge it first");

  if (cmd.kind == CommandKind::kMoveAbsolute || cmd.kind == CommandKind::kMoveRelative) {
    const bool relative = cmd.kind == CommandKind::kMoveRelative;
    const char* what = relative ? "increment" : "target";
    const Coords v = ToCoords(cmd.target);
    for (int i = 0; i < kNumAxes; ++i)
      if (!std::isfinite(v[i])) return InvalidInput(std::string(AxisName(i)) + " " + what + " is not finite");
    for (int i = 0; i < kNumAxes; ++i) {
      const Range& r = L.travel[i];
      const double bound = L.absurd_factor * (relative ? r.max - r.min : std::max(-r.min, r.max));
      if (std::abs(v[i]) > bound)
        return InvalidInput(std::string(AxisName(i)) + " " + what + " " + FormatValue(i, v[i]) +
                            " is absurd (beyond " + FormatValue(i, bound) +
                            "); units are um and rad");
    }
    const Coords raw = relative ? Coords(RelativeReference(state, options) + v) : v;
    const Coords target = MoveTarget(cmd, state, options);
    for (int i = 0; i < kNumAxes; ++i) {
      const Range& r = L.travel[i];
      if (!r.Contains(raw[i]) || !r.Contains(target[i])) {
        std::string reason = std::string(AxisName(i)) + " target " + FormatValue(i, raw[i]);
        if (relative)
          reason += " (setpoint " + FormatValue(i, raw[i] - v[i]) + " + increment " + FormatValue(i, v[i]) + ")";
        return Refused(reason + " outside travel " + FormatRange(i, r));
      }
    }
    return Status::Ok();
  }

  // Velocity.
  for (int i = 0; i < kNumAxes; ++i)
    if (!std::isfinite(cmd.twist[i])) return InvalidInput(std::string("twist ") + TwistName(i) + " is not finite");
  if (!std::isfinite(cmd.timeout_s) || cmd.timeout_s < L.min_velocity_timeout_s ||
      cmd.timeout_s > L.max_velocity_timeout_s) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "velocity timeout_s %.6g must lie in [%.6g, %.6g] s (the watchdog)",
                  cmd.timeout_s, L.min_velocity_timeout_s, L.max_velocity_timeout_s);
    return InvalidInput(buf);
  }
  const Coords qdot1 = CoordRatesFromTwist(cmd.twist, state.q);
  for (int i = 0; i < kNumAxes; ++i) {
    const double vmax = L.MaxSpeed(i);
    if (std::abs(qdot1[i]) > L.absurd_factor * vmax)
      return InvalidInput(std::string(RateName(i)) + " " + FormatRate(i, qdot1[i]) + " is absurd (beyond " +
                          FormatRate(i, L.absurd_factor * vmax) + "); units are um/s and rad/s");
    if (std::abs(qdot1[i]) > vmax)
      return Refused(std::string(RateName(i)) + " " + FormatRate(i, qdot1[i]) + " exceeds the max speed " +
                     FormatRate(i, vmax));
  }
  // Envelope, until the watchdog has braked the stage to rest: the rates ramp
  // from v0 to v1 (synchronised, tA = RampDuration), v1 holds until the
  // timeout, then the brake. Each coordinate moves at most
  //   max(v0, v1, 0) · (tA + max(|v0|, |v1|) / brake)   (the ramp, or a brake
  //                                                      from inside it)
  // + max(v1, 0) · (timeout + |v1| / brake)             (v1 held, its brake)
  // on the high side (mirrored on the low side). A zero command thus only
  // needs room to ramp down: it is never refused for the speed it stops.
  const Coords& qdot0 = state.qdot;
  Coords accel;
  for (int j = 0; j < kNumAxes; ++j) accel[j] = L.MaxAccel(j);
  const double tA = RampDuration(qdot0, qdot1, accel);
  for (int i = 0; i < kNumAxes; ++i) {
    const Range& r = L.travel[i];
    const double vmax01 = std::max(std::abs(qdot0[i]), std::abs(qdot1[i]));
    const double ramp_s = tA + vmax01 / L.BrakeAccel(i);
    const double hold_s = cmd.timeout_s + std::abs(qdot1[i]) / L.BrakeAccel(i);
    const double hi = state.q[i] + std::max({qdot0[i], qdot1[i], 0.0}) * ramp_s + std::max(qdot1[i], 0.0) * hold_s;
    const double lo = state.q[i] + std::min({qdot0[i], qdot1[i], 0.0}) * ramp_s + std::min(qdot1[i], 0.0) * hold_s;
    if (hi > r.max || lo < r.min) {
      const double reach = hi > r.max ? hi : lo;
      return Refused("velocity would leave travel: " + std::string(AxisName(i)) + " could reach " +
                     FormatValue(i, reach) + " before the watchdog stops it (travel " + FormatRange(i, r) +
                     "); lower the rate or the timeout");
    }
  }
  return Status::Ok();
}

Transition StopMotion(const MotionState& state, const StageOptions& options, const std::string& reason,
                      const ActiveCommand& stop_command) {
  Transition out{Status::Ok(), state, {}};
  MotionState& s = out.state;
  if (s.active.id != 0) out.events.push_back(MakeEvent(s.active, EventKind::kAborted, s, options, "stop: " + reason));
  s.active = {};
  s.deadline_s.reset();
  s.pending_goal.reset();
  if (stop_command.id != 0) s.last_command_id = stop_command.id;
  switch (s.segment) {
    case Segment::kFault:
      s.fault.clear();
      s.setpoint = s.q;
      StartSegment(&s, Segment::kIdle);
      break;
    case Segment::kIdle:
    case Segment::kSettle:
      s.setpoint = s.q;
      break;
    case Segment::kLine:
    case Segment::kRamp:
    case Segment::kCruise:
      s.setpoint = Quantise(BrakeRestPoint(s, options.limits), options);
      StartRamp(&s, Coords::Zero(), BrakeVector(options.limits));
      break;
  }
  // A stop *command* is DONE once the stage is settled (at once if it already is).
  if (stop_command.id != 0) {
    if (s.segment == Segment::kIdle)
      out.events.push_back(MakeEvent(stop_command, EventKind::kDone, s, options, "settled"));
    else
      s.active = stop_command;
  }
  return out;
}

Transition InjectFault(const MotionState& state, const StageOptions& options, const std::string& reason) {
  Transition out{Status::Ok(), state, {}};
  EnterFault(&out.state, options, reason, &out.events);
  return out;
}

Transition Apply(const Command& cmd, const MotionState& state, const StageOptions& options,
                 const Coords& landing_error) {
  Transition out{Validate(cmd, state, options), state, {}};
  if (!out.status.ok()) return out;
  if (cmd.kind == CommandKind::kStop) {
    out = StopMotion(state, options, "stop command " + std::to_string(cmd.id), {cmd.id, cmd.requester, cmd.kind});
    return out;
  }
  MotionState& s = out.state;
  const bool renewal = cmd.kind == CommandKind::kVelocity && s.active.kind == CommandKind::kVelocity;
  if (s.active.id != 0 && !renewal)
    out.events.push_back(MakeEvent(s.active, EventKind::kAborted, s, options,
                                   "superseded by command " + std::to_string(cmd.id) + " (" +
                                       ToString(cmd.kind) + ")"));
  s.last_command_id = cmd.id;
  s.active = {cmd.id, cmd.requester, cmd.kind};

  if (cmd.kind == CommandKind::kVelocity) {
    s.pending_goal.reset();
    StartRamp(&s, CoordRatesFromTwist(cmd.twist, s.q), AccelVector(options.limits));
    s.deadline_s = s.time_s + cmd.timeout_s;
    s.velocity_timeout_s = cmd.timeout_s;
    return out;
  }

  const Coords target = MoveTarget(cmd, state, options);
  // Where it really lands: the target plus the repeatability draw, still on the
  // resolution grid and (being an error, not a command) inside travel.
  Coords landing = target + landing_error;
  for (int i = 0; i < kNumAxes; ++i)
    landing[i] = std::clamp(landing[i], options.limits.travel[i].min, options.limits.travel[i].max);
  landing = Quantise(landing, options);
  for (int i = 0; i < kNumAxes; ++i)  // quantising at a limit must not step outside it
    if (!options.limits.travel[i].Contains(landing[i])) landing[i] = target[i];
  s.setpoint = target;
  s.deadline_s.reset();
  if (s.qdot.isZero(0.0)) {
    StartLine(&s, landing, options.limits);
  } else {
    // Moving: brake hard along the current path, then start the line from rest.
    StartRamp(&s, Coords::Zero(), BrakeVector(options.limits));
    s.pending_goal = landing;
  }
  return out;
}

Advanced Advance(const MotionState& state, double dt_s, const StageOptions& options) {
  SEMVS_THROW_UNLESS(std::isfinite(dt_s) && dt_s >= 0, "Advance: dt_s must be finite and >= 0, got " << dt_s);
  Advanced out{state, {}};
  MotionState& s = out.state;
  const double t_end = state.time_s + dt_s;
  // Each pass either ends the step or crosses one segment boundary; a chain of
  // boundaries is at most watchdog -> brake -> settle -> idle or line -> settle -> idle.
  for (int pass = 0; pass < 32; ++pass) {
    double t_event = SegmentEnd(s, options);
    const bool watchdog = s.deadline_s && *s.deadline_s <= t_event;
    if (watchdog) t_event = *s.deadline_s;
    if (t_event > t_end) {
      EvaluateAt(&s, t_end);
      CheckTravel(&s, options, &out.events);
      break;
    }
    EvaluateAt(&s, std::max(t_event, s.time_s));
    if (!CheckTravel(&s, options, &out.events)) continue;
    if (watchdog)
      OnWatchdog(&s, options, &out.events);
    else
      OnSegmentEnd(&s, options, &out.events);
  }
  s.time_s = t_end;
  return out;
}

std::optional<double> TimeToRest(const MotionState& state, const StageOptions& options) {
  MotionState s = state;
  double total = 0;
  for (int pass = 0; pass < 16; ++pass) {
    if (s.deadline_s || s.segment == Segment::kFault || s.segment == Segment::kCruise) return std::nullopt;
    if (s.segment == Segment::kIdle) return total;
    const double remaining = std::max(0.0, SegmentEnd(s, options) - s.time_s);
    s = Advance(s, remaining, options).state;
    total += remaining;
  }
  return std::nullopt;
}

}  // namespace semvs::stage
