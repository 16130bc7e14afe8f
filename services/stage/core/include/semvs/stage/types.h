#pragma once
// Value types of the stage core: limits, options, commands, events, status.
//
// The stage is a SmarPod-like hexapod (thesis §5.2.1, Table 5.1). Its pose is
// a semvs::Pose6 read as six *coordinates*
//   q = (x_um, y_um, z_um, rx_rad, ry_rad, rz_rad),
// with the top-plate transform of sim.h (the pivot convention):
//   F_T_o = Trans(t) * Trans(p) * R(rx, ry, rz) * Trans(-p),  R = Rz*Ry*Rx,
// p the pivot in plate coordinates. So (x, y, z) is the displacement of the
// pivot point, and rotations turn the plate about the pivot.
//
// Units: micrometres, radians, seconds everywhere (names say so). Travel
// ranges, resolution, speeds and accelerations are per coordinate.
#include <array>
#include <cstdint>
#include <string>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include "semvs/common/option_table.h"
#include "semvs/common/pose.h"
#include "semvs/common/status.h"

namespace semvs::stage {

inline constexpr int kNumAxes = 6;
// Coordinates (or coordinate rates) in the order x, y, z, rx, ry, rz.
using Coords = Vector6d;

// "x_um", "y_um", "z_um", "rx_rad", "ry_rad", "rz_rad".
const char* AxisName(int axis);
inline bool IsLinearAxis(int axis) { return axis < 3; }

struct Range {
  double min = 0;
  double max = 0;
  bool Contains(double v) const { return v >= min && v <= max; }
  double HalfSpan() const { return 0.5 * (max - min); }
};

// What the stage may do. Defaults: Table 5.1 travel; speeds and accelerations
// are assumptions in the range of SmarAct piezo hexapods (the thesis gives none).
struct Limits {
  std::array<Range, kNumAxes> travel = {{{-6000.0, 6000.0},
                                         {-6000.0, 6000.0},
                                         {-3000.0, 3000.0},
                                         {-8.0 * kDegToRad, 8.0 * kDegToRad},
                                         {-8.0 * kDegToRad, 8.0 * kDegToRad},
                                         {-15.0 * kDegToRad, 15.0 * kDegToRad}}};
  double max_linear_speed_um_s = 2000.0;
  double max_angular_speed_rad_s = 10.0 * kDegToRad;
  double max_linear_accel_um_s2 = 20000.0;
  double max_angular_accel_rad_s2 = 100.0 * kDegToRad;
  // Stop, watchdog expiry and pre-emption brake this many times harder than
  // the normal acceleration (an emergency deceleration).
  double brake_accel_factor = 10.0;
  // Velocity commands must carry a watchdog timeout in this range.
  double min_velocity_timeout_s = 0.005;
  double max_velocity_timeout_s = 5.0;
  // A value more than this many times the travel half-span (or the max speed)
  // is "absurd": almost surely a unit error (mm or degrees for um or rad).
  double absurd_factor = 10.0;

  double MaxSpeed(int axis) const {
    return IsLinearAxis(axis) ? max_linear_speed_um_s : max_angular_speed_rad_s;
  }
  double MaxAccel(int axis) const {
    return IsLinearAxis(axis) ? max_linear_accel_um_s2 : max_angular_accel_rad_s2;
  }
  double BrakeAccel(int axis) const { return brake_accel_factor * MaxAccel(axis); }
  bool IsValid(std::string* why) const;
};

// How simulated time relates to the wall clock (sim backend only).
enum class TimeMode {
  // Point-to-point moves (and the brake + settle after a stop or watchdog)
  // complete at once: simulated time jumps to their end. Velocity motions are
  // open-ended and run on the wall clock, as does the watchdog. Default.
  kFast,
  // Everything runs on the wall clock.
  kRealTime,
};
const char* ToString(TimeMode mode);

struct StageOptions {
  Limits limits;
  // Closed-loop resolution (Table 5.1): every target and every reported pose
  // lies on this grid.
  double resolution_um = 0.001;
  double resolution_rad = 1e-6;
  // Time between the end of a profile and "settled".
  double settle_time_s = 0.02;
  // Repeatability: each point-to-point move lands at target + N(0, sigma^2)
  // per coordinate (seeded). Zero disables it.
  double repeatability_um = 0.005;
  double repeatability_rad = 1e-6;
  // Pivot in top-plate coordinates (see the header comment).
  Eigen::Vector3d pivot_um = Eigen::Vector3d::Zero();
  uint64_t seed = 1;
  TimeMode time_mode = TimeMode::kFast;
  Pose6 initial_pose;  // must lie inside travel

  double Resolution(int axis) const { return IsLinearAxis(axis) ? resolution_um : resolution_rad; }
  double Repeatability(int axis) const {
    return IsLinearAxis(axis) ? repeatability_um : repeatability_rad;
  }
  bool IsValid(std::string* why) const;
};

// Reads options from YAML; absent keys keep their defaults, unknown keys and
// invalid values throw InputError. Keys (angles in degrees, as a user writes them):
//   travel: {x_um: [min, max], y_um: .., z_um: .., rx_deg: .., ry_deg: .., rz_deg: ..}
//   max_linear_speed_um_s, max_angular_speed_deg_s, max_linear_accel_um_s2,
//   max_angular_accel_deg_s2, brake_accel_factor, min_velocity_timeout_s,
//   max_velocity_timeout_s, absurd_factor, resolution_um, resolution_urad,
//   settle_time_s, repeatability_um, repeatability_urad, pivot_um: [x, y, z],
//   seed, time_mode: fast|realtime, initial_pose: [x_um, y_um, z_um, rx_deg, ry_deg, rz_deg]
StageOptions ReadStageOptions(const YAML::Node& node);
// The declared table behind ReadStageOptions (docs/stage.md carries it).
const OptionTable<StageOptions>& StageOptionTable();

enum class CommandKind { kMoveAbsolute, kMoveRelative, kVelocity, kStop };
const char* ToString(CommandKind kind);

// One stage command. Build them with the named constructors.
struct Command {
  uint64_t id = 0;
  std::string requester;  // who sent it (DDS: the requester's GUID prefix)
  CommandKind kind = CommandKind::kStop;
  // kMoveAbsolute: the target pose. kMoveRelative: the per-coordinate
  // increment, added to the stage's setpoint (see motion.h).
  Pose6 target;
  // kVelocity: (v_um_s; w_rad_s), the pivot's linear velocity and the plate's
  // angular velocity, both in the stage base frame F_F.
  Twist6 twist = Twist6::Zero();
  // kVelocity: stop unless renewed within this time (the watchdog).
  double timeout_s = 0;

  static Command MoveAbsolute(uint64_t id, const Pose6& target);
  static Command MoveRelative(uint64_t id, const Pose6& delta);
  static Command Velocity(uint64_t id, const Twist6& twist, double timeout_s);
  static Command Stop(uint64_t id);
};

// The published motion state (same values as the IDL's MotionState).
enum class MotionPhase { kSettled, kMoving, kSettling, kFault };
const char* ToString(MotionPhase phase);

// The terminal outcome of an accepted command.
//  - kDone: a point-to-point move ended and settled (pose = where it settled).
//  - kAborted: a move or a velocity motion ended early: stop, watchdog,
//    commander lost, fault, or superseded by a newer command (reason says which).
// A velocity command renewed by another velocity command has no terminal event.
enum class EventKind { kDone, kAborted };
const char* ToString(EventKind kind);

struct CommandEvent {
  uint64_t command_id = 0;
  std::string requester;
  EventKind kind = EventKind::kDone;
  Pose6 pose;
  std::string reason;
};

// What a backend reports (published as rt/semvs/stage/state).
struct StageStatus {
  double time_s = 0;       // the backend's clock (sim: simulated time)
  Pose6 pose;              // quantised to the resolution
  Twist6 velocity = Twist6::Zero();  // (v_um_s; w_rad_s) like Command::twist
  MotionPhase motion = MotionPhase::kSettled;
  uint64_t last_command_id = 0;  // last accepted command
  std::string fault;             // non-empty iff motion == kFault
};

}  // namespace semvs::stage
