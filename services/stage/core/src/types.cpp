#include "semvs/stage/types.h"

#include <cmath>
#include <sstream>
#include <vector>

#include "semvs/common/yaml_options.h"

namespace semvs::stage {

const char* AxisName(int axis) {
  static const char* kNames[kNumAxes] = {"x_um", "y_um", "z_um", "rx_rad", "ry_rad", "rz_rad"};
  return axis >= 0 && axis < kNumAxes ? kNames[axis] : "?";
}

namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

bool PositiveFinite(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

bool Limits::IsValid(std::string* why) const {
  for (int i = 0; i < kNumAxes; ++i) {
    const Range& r = travel[i];
    if (!std::isfinite(r.min) || !std::isfinite(r.max) || !(r.min < r.max))
      return Fail(why, std::string("travel of ") + AxisName(i) + " must be a finite range with min < max");
    if (!r.Contains(0.0))
      return Fail(why, std::string("travel of ") + AxisName(i) + " must contain 0 (the home pose)");
  }
  if (travel[3].max >= 1.5 || travel[4].max >= 1.5 || travel[3].min <= -1.5 || travel[4].min <= -1.5)
    return Fail(why, "rx/ry travel must stay well inside +-90 deg (the angle-rate map is singular there)");
  if (!PositiveFinite(max_linear_speed_um_s) || !PositiveFinite(max_angular_speed_rad_s))
    return Fail(why, "max speeds must be positive and finite");
  if (!PositiveFinite(max_linear_accel_um_s2) || !PositiveFinite(max_angular_accel_rad_s2))
    return Fail(why, "max accelerations must be positive and finite");
  if (!std::isfinite(brake_accel_factor) || brake_accel_factor < 1)
    return Fail(why, "brake_accel_factor must be >= 1");
  if (!PositiveFinite(min_velocity_timeout_s) || !PositiveFinite(max_velocity_timeout_s) ||
      min_velocity_timeout_s > max_velocity_timeout_s)
    return Fail(why, "velocity timeouts must satisfy 0 < min <= max");
  if (!std::isfinite(absurd_factor) || absurd_factor < 1) return Fail(why, "absurd_factor must be >= 1");
  return true;
}

const char* ToString(TimeMode mode) { return mode == TimeMode::kFast ? "fast" : "realtime"; }

bool StageOptions::IsValid(std::string* why) const {
  if (!limits.IsValid(why)) return false;
  if (!PositiveFinite(resolution_um) || !PositiveFinite(resolution_rad))
    return Fail(why, "resolutions must be positive and finite");
  if (resolution_um > 1.0 || resolution_rad > 1e-3)
    return Fail(why, "resolutions coarser than 1 um / 1 mrad are not a positioning stage");
  if (!std::isfinite(settle_time_s) || settle_time_s < 0) return Fail(why, "settle_time_s must be >= 0");
  if (!std::isfinite(repeatability_um) || repeatability_um < 0 || !std::isfinite(repeatability_rad) ||
      repeatability_rad < 0)
    return Fail(why, "repeatability must be >= 0");
  if (repeatability_um > 10.0 || repeatability_rad > 1e-3)
    return Fail(why, "repeatability above 10 um / 1 mrad is not 'small'");
  if (!pivot_um.allFinite() || pivot_um.cwiseAbs().maxCoeff() > 1e5)
    return Fail(why, "pivot_um must be finite and within 100 mm");
  if (!initial_pose.AllFinite()) return Fail(why, "initial_pose must be finite");
  const Vector6d q = initial_pose.AsVector();
  for (int i = 0; i < kNumAxes; ++i)
    if (!limits.travel[i].Contains(q[i]))
      return Fail(why, std::string("initial_pose ") + AxisName(i) + " outside travel");
  return true;
}

namespace {

std::array<double, 2> ReadPair(const YAML::Node& node, const std::string& key) {
  SEMVS_THROW_UNLESS(node.IsSequence() && node.size() == 2, "travel." << key << " must be [min, max]");
  try {
    return {node[0].as<double>(), node[1].as<double>()};
  } catch (const YAML::Exception& e) {
    SEMVS_THROW_UNLESS(false, "travel." << key << ": " << e.what());
  }
  return {};
}

std::vector<double> ReadVector(const YAML::Node& node, const char* key, size_t n) {
  std::vector<double> v;
  try {
    v = node[key].as<std::vector<double>>();
  } catch (const YAML::Exception& e) {
    SEMVS_THROW_UNLESS(false, "option '" << key << "': " << e.what());
  }
  SEMVS_THROW_UNLESS(v.size() == n, "option '" << key << "' needs " << n << " numbers, got " << v.size());
  return v;
}

}  // namespace

StageOptions ReadStageOptions(const YAML::Node& node) {
  StageOptions o;
  if (!node || node.IsNull()) return o;
  SEMVS_THROW_UNLESS(node.IsMap(), "stage options must be a map");
  RejectUnknownKeys(node,
                    {"travel", "max_linear_speed_um_s", "max_angular_speed_deg_s", "max_linear_accel_um_s2",
                     "max_angular_accel_deg_s2", "brake_accel_factor", "min_velocity_timeout_s",
                     "max_velocity_timeout_s", "absurd_factor", "resolution_um", "resolution_urad",
                     "settle_time_s", "repeatability_um", "repeatability_urad", "pivot_um", "seed",
                     "time_mode", "initial_pose"},
                    "stage options");
  Limits& l = o.limits;
  if (const YAML::Node t = node["travel"]) {
    static const char* kKeys[kNumAxes] = {"x_um", "y_um", "z_um", "rx_deg", "ry_deg", "rz_deg"};
    RejectUnknownKeys(t, {"x_um", "y_um", "z_um", "rx_deg", "ry_deg", "rz_deg"}, "stage options travel");
    for (int i = 0; i < kNumAxes; ++i) {
      if (!t[kKeys[i]]) continue;
      const auto pair = ReadPair(t[kKeys[i]], kKeys[i]);
      const double scale = IsLinearAxis(i) ? 1.0 : kDegToRad;
      l.travel[i] = {pair[0] * scale, pair[1] * scale};
    }
  }
  double deg = l.max_angular_speed_rad_s * kRadToDeg;
  ReadOpt(node, "max_angular_speed_deg_s", &deg);
  l.max_angular_speed_rad_s = deg * kDegToRad;
  deg = l.max_angular_accel_rad_s2 * kRadToDeg;
  ReadOpt(node, "max_angular_accel_deg_s2", &deg);
  l.max_angular_accel_rad_s2 = deg * kDegToRad;
  ReadOpt(node, "max_linear_speed_um_s", &l.max_linear_speed_um_s);
  ReadOpt(node, "max_linear_accel_um_s2", &l.max_linear_accel_um_s2);
  ReadOpt(node, "brake_accel_factor", &l.brake_accel_factor);
  ReadOpt(node, "min_velocity_timeout_s", &l.min_velocity_timeout_s);
  ReadOpt(node, "max_velocity_timeout_s", &l.max_velocity_timeout_s);
  ReadOpt(node, "absurd_factor", &l.absurd_factor);
  ReadOpt(node, "resolution_um", &o.resolution_um);
  double urad = o.resolution_rad * 1e6;
  ReadOpt(node, "resolution_urad", &urad);
  o.resolution_rad = urad * 1e-6;
  ReadOpt(node, "settle_time_s", &o.settle_time_s);
  ReadOpt(node, "repeatability_um", &o.repeatability_um);
  urad = o.repeatability_rad * 1e6;
  ReadOpt(node, "repeatability_urad", &urad);
  o.repeatability_rad = urad * 1e-6;
  if (node["pivot_um"]) {
    const auto p = ReadVector(node, "pivot_um", 3);
    o.pivot_um = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  ReadOpt(node, "seed", &o.seed);
  if (node["time_mode"]) {
    std::string mode;
    ReadOpt(node, "time_mode", &mode);
    SEMVS_THROW_UNLESS(mode == "fast" || mode == "realtime",
                       "time_mode must be 'fast' or 'realtime', got '" << mode << "'");
    o.time_mode = mode == "fast" ? TimeMode::kFast : TimeMode::kRealTime;
  }
  if (node["initial_pose"]) {
    const auto p = ReadVector(node, "initial_pose", 6);
    o.initial_pose = {p[0], p[1], p[2], p[3] * kDegToRad, p[4] * kDegToRad, p[5] * kDegToRad};
  }
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), "stage options: " << why);
  return o;
}

const char* ToString(CommandKind kind) {
  switch (kind) {
    case CommandKind::kMoveAbsolute: return "move_absolute";
    case CommandKind::kMoveRelative: return "move_relative";
    case CommandKind::kVelocity: return "velocity";
    case CommandKind::kStop: return "stop";
  }
  return "?";
}

Command Command::MoveAbsolute(uint64_t id, const Pose6& target) {
  Command c;
  c.id = id;
  c.kind = CommandKind::kMoveAbsolute;
  c.target = target;
  return c;
}

Command Command::MoveRelative(uint64_t id, const Pose6& delta) {
  Command c;
  c.id = id;
  c.kind = CommandKind::kMoveRelative;
  c.target = delta;
  return c;
}

Command Command::Velocity(uint64_t id, const Twist6& twist, double timeout_s) {
  Command c;
  c.id = id;
  c.kind = CommandKind::kVelocity;
  c.twist = twist;
  c.timeout_s = timeout_s;
  return c;
}

Command Command::Stop(uint64_t id) {
  Command c;
  c.id = id;
  c.kind = CommandKind::kStop;
  return c;
}

const char* ToString(MotionPhase phase) {
  switch (phase) {
    case MotionPhase::kSettled: return "settled";
    case MotionPhase::kMoving: return "moving";
    case MotionPhase::kSettling: return "settling";
    case MotionPhase::kFault: return "fault";
  }
  return "?";
}

const char* ToString(EventKind kind) { return kind == EventKind::kDone ? "done" : "aborted"; }

}  // namespace semvs::stage
