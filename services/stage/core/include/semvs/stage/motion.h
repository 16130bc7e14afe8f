#pragma once
// The stage's motion model as pure functions over values:
//   Validate(cmd, state, options)            -> Status (accepted or why not)
//   Apply(cmd, state, options, landing_err)  -> {status, next state, events}
//   Advance(state, dt, options)              -> {next state, events}
// Nothing here reads a clock or a random generator: the backend (backend.h)
// owns those and passes time steps and the repeatability draw in.
//
// Motion is a sequence of segments, each evaluated in closed form so that
// Advance is exact for any dt (one step of 10 s equals 10^4 steps of 1 ms):
//   kLine    point-to-point: a straight line in coordinate space with a
//            synchronised trapezoidal profile (all axes start and stop
//            together; per-axis speed and acceleration limits hold);
//   kRamp    velocity change at constant acceleration, synchronised (all axes
//            reach the new rates together); with zero final rates it is a brake;
//   kCruise  constant coordinate rates (a velocity command) until its watchdog
//            deadline;
//   kSettle  at rest at the landing pose for settle_time_s;
//   kIdle    settled; kFault halted until a stop acknowledges it.
//
// State machine (published MotionPhase in brackets):
//   kIdle [settled] --move--> kLine [moving] --end--> kSettle [settling]
//        --settle_time--> kIdle (event kDone)
//   any --velocity--> kRamp [moving] --> kCruise [moving]
//        --deadline (watchdog, event kAborted)--> brake kRamp --> kSettle --> kIdle
//   moving --move--> brake kRamp --> kLine (a move while moving brakes first)
//   any --stop--> brake kRamp [moving] --> kSettle --> kIdle;   kFault --stop--> kIdle
//
// Safety invariants: a move's target lies inside travel (the travel box is
// convex, so the whole straight line does); a velocity command is accepted
// only if every position it can reach before the watchdog brakes it to rest
// lies inside travel (conservative bound in Validate). Nothing is ever clipped.
#include <optional>
#include <string>
#include <vector>

#include "semvs/stage/types.h"

namespace semvs::stage {

// Coordinates <-> Pose6 (same order, same units).
Coords ToCoords(const Pose6& p);
Pose6 ToPose(const Coords& q);

// Rounds every coordinate to the resolution grid (Table 5.1: 1 nm, 1 urad).
Coords Quantise(const Coords& q, const StageOptions& options);

// Angular velocity <-> rates of the fixed-axis angles. For R = Rz(c) Ry(b) Rx(a):
//   w = ċ e_z + ḃ Rz e_y + ȧ Rz Ry e_x = E(a, b, c) (ȧ, ḃ, ċ),
//   E = [[cos c cos b, -sin c, 0], [sin c cos b, cos c, 0], [-sin b, 0, 1]],
// singular only at b = ±90°, far outside the travel. Linear parts are equal:
// the pivot moves with v.
Coords CoordRatesFromTwist(const Twist6& twist, const Coords& q);
Twist6 TwistFromCoordRates(const Coords& qdot, const Coords& q);

// The top-plate transform F_T_o of this pose with the pivot (header of types.h).
Eigen::Isometry3d PlateTransform(const Pose6& pose, const Eigen::Vector3d& pivot_um);

// A synchronised trapezoidal profile along the line start -> goal, as a path
// parameter s in [0, 1]: q(t) = start + s(t) (goal - start). The path rate and
// acceleration bounds are the tightest of the axes:
//   sdot_max = min_i vmax_i / |d_i|,   sddot_max = min_i amax_i / |d_i|.
// Triangle if sdot_max^2 / sddot_max >= 1 (never reaches cruise), else
// trapezoid with t_accel = sdot_max / sddot_max and cruise 1/sdot_max - t_accel.
struct LineProfile {
  Coords start = Coords::Zero();
  Coords goal = Coords::Zero();
  double path_accel_1_s2 = 0;  // sddot
  double peak_rate_1_s = 0;    // sdot reached (cruise or triangle peak)
  double t_accel_s = 0;
  double t_cruise_s = 0;
  double duration_s = 0;

  double PathAt(double t_s) const;      // s(t), clamped to [0, 1]
  double PathRateAt(double t_s) const;  // sdot(t)
  Coords PositionAt(double t_s) const { return start + PathAt(t_s) * (goal - start); }
  Coords RateAt(double t_s) const { return PathRateAt(t_s) * (goal - start); }
};
LineProfile PlanLine(const Coords& start, const Coords& goal, const Limits& limits);

// Duration of a synchronised ramp between two rate vectors at accelerations
// `accel` per axis: max_i |v1_i - v0_i| / accel_i.
double RampDuration(const Coords& v0, const Coords& v1, const Coords& accel);

enum class Segment { kIdle, kLine, kRamp, kCruise, kSettle, kFault };
const char* ToString(Segment segment);

// The accepted command the stage is working on (its terminal event is pending).
struct ActiveCommand {
  uint64_t id = 0;  // 0: none
  std::string requester;
  CommandKind kind = CommandKind::kStop;
};

// The complete motion state. A value: copy it, compare it, advance it.
struct MotionState {
  double time_s = 0;
  Coords q = Coords::Zero();     // true coordinates (continuous while moving)
  Coords qdot = Coords::Zero();  // coordinate rates
  // Reference of relative moves: the nominal target of the last move (in
  // progress or finished), or the pose where the stage came (or will come) to
  // rest after a velocity motion or a stop. Relative moves therefore compose
  // exactly and repeatability errors do not accumulate (as in SmarAct closed-loop
  // controllers, where relative targets add to the current target).
  Coords setpoint = Coords::Zero();
  Segment segment = Segment::kIdle;
  double segment_start_s = 0;
  Coords segment_q0 = Coords::Zero();  // q at segment start
  Coords segment_v0 = Coords::Zero();  // qdot at segment start
  LineProfile line;                    // kLine
  Coords ramp_v1 = Coords::Zero();     // kRamp: final rates
  double ramp_duration_s = 0;          // kRamp
  // Watchdog deadline of a velocity motion (kRamp towards non-zero rates, kCruise).
  std::optional<double> deadline_s;
  double velocity_timeout_s = 0;       // the timeout that set the deadline
  // A move waiting for the current brake ramp to reach rest.
  std::optional<Coords> pending_goal;
  ActiveCommand active;
  uint64_t last_command_id = 0;
  std::string fault;

  MotionPhase Phase() const;
};

// The initial state: at rest at options.initial_pose (quantised), settled.
MotionState InitialState(const StageOptions& options, double time_s = 0);

// The published view of a state: quantised pose, twist, phase.
StageStatus StatusOf(const MotionState& state, const StageOptions& options);

// Whether `cmd` would be accepted now. Reasons name the coordinate, the value
// and the limit, e.g. "refused: x_um target 7000 outside travel [-6000, 6000]".
//  - kInvalidInput: NaN/inf, zero or unusable timeout, absurd magnitudes;
//  - kRefused: outside travel, faster than the max speed, a fault is pending.
// kStop is always accepted.
Status Validate(const Command& cmd, const MotionState& state, const StageOptions& options);

// The reference of relative moves: state.setpoint, or, during a velocity
// motion, where the hard brake that precedes the move brings the stage to rest.
Coords RelativeReference(const MotionState& state, const StageOptions& options);

// The absolute target a move command asks for (relative: setpoint + delta),
// quantised. Only meaningful for kMoveAbsolute / kMoveRelative.
Coords MoveTarget(const Command& cmd, const MotionState& state, const StageOptions& options);

// Where a hard brake (brake accelerations) started now would come to rest.
Coords BrakeRestPoint(const MotionState& state, const Limits& limits);

struct Transition {
  Status status;  // ok: accepted; otherwise refused and `state` is unchanged
  MotionState state;
  std::vector<CommandEvent> events;  // e.g. the aborted predecessor
};

// Validates and starts `cmd` at state.time_s. `landing_error` (coordinates) is
// the repeatability draw added to a move's target (ignored by other kinds).
Transition Apply(const Command& cmd, const MotionState& state, const StageOptions& options,
                 const Coords& landing_error = Coords::Zero());

// Halts at once with the brake accelerations; the active command (if any) is
// aborted with `reason`; a fault is acknowledged (cleared). Never refused.
// `stop_command` (id 0: none, e.g. the stop topic) is the stop command itself,
// which becomes the active command and is DONE once the stage is settled.
Transition StopMotion(const MotionState& state, const StageOptions& options, const std::string& reason,
                      const ActiveCommand& stop_command = {});

// Puts the stage into kFault at once (rates zero), aborting the active command.
Transition InjectFault(const MotionState& state, const StageOptions& options, const std::string& reason);

struct Advanced {
  MotionState state;
  std::vector<CommandEvent> events;  // done / aborted (watchdog) during the step
};

// Advances simulated time by dt_s >= 0 through as many segments as it spans.
Advanced Advance(const MotionState& state, double dt_s, const StageOptions& options);

// Time until the stage is settled without any new command, or nullopt when
// that is open-ended (a velocity motion: only the watchdog ends it).
std::optional<double> TimeToRest(const MotionState& state, const StageOptions& options);

}  // namespace semvs::stage
