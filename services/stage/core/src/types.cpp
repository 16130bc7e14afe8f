#include "semvs/stage/types.h"

#include <cmath>
#include <sstream>
#include <vector>

#include "semvs/common/option_table.h"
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

// `value` is the key's node: [a, b, ...] with exactly n numbers.
std::vector<double> ReadVector(const YAML::Node& value, const char* key, size_t n) {
  std::vector<double> v;
  try {
    v = value.as<std::vector<double>>();
  } catch (const YAML::Exception& e) {
    SEMVS_THROW_UNLESS(false, "option '" << key << "': " << e.what());
  }
  SEMVS_THROW_UNLESS(v.size() == n, "option '" << key << "' needs " << n << " numbers, got " << v.size());
  return v;
}

}  // namespace

const OptionTable<StageOptions>& StageOptionTable() {
  using O = StageOptions;
  using L = Limits;
  auto lim = [](double L::*m) { return std::function<double&(O&)>([m](O& o) -> double& { return o.limits.*m; }); };
  auto own = [](double O::*m) { return std::function<double&(O&)>([m](O& o) -> double& { return o.*m; }); };
  static const auto table =
      OptionTable<O>("stage options")
          .AddCustom("travel", "{x_um: [min, max], y_um, z_um, rx_deg, ry_deg, rz_deg}",
                     "travel per axis; each range contains 0 (home); rx, ry inside ±86 deg",
                     [](const YAML::Node& t, O* o) {
                       static const char* kKeys[kNumAxes] = {"x_um", "y_um", "z_um", "rx_deg", "ry_deg", "rz_deg"};
                       RejectUnknownKeys(t, {"x_um", "y_um", "z_um", "rx_deg", "ry_deg", "rz_deg"},
                                         "stage options travel");
                       for (int i = 0; i < kNumAxes; ++i) {
                         if (!t[kKeys[i]]) continue;
                         const auto pair = ReadPair(t[kKeys[i]], kKeys[i]);
                         const double scale = IsLinearAxis(i) ? 1.0 : kDegToRad;
                         o->limits.travel[i] = {pair[0] * scale, pair[1] * scale};
                       }
                     },
                     [](const O& o) {
                       std::ostringstream s;
                       const char* k[kNumAxes] = {"x_um", "y_um", "z_um", "rx_deg", "ry_deg", "rz_deg"};
                       for (int i = 0; i < kNumAxes; ++i) {
                         const double f = IsLinearAxis(i) ? 1.0 : kRadToDeg;
                         s << (i ? ", " : "") << k[i] << ": [" << o.limits.travel[i].min * f << ", "
                           << o.limits.travel[i].max * f << "]";
                       }
                       return s.str();
                     })
          .AddVia<double>("max_linear_speed_um_s", lim(&L::max_linear_speed_um_s), Above(0), "x, y, z speed limit")
          .AddVia<double>("max_angular_speed_deg_s", lim(&L::max_angular_speed_rad_s), Above(0),
                          "rx, ry, rz speed limit", kDegToRad)
          .AddVia<double>("max_linear_accel_um_s2", lim(&L::max_linear_accel_um_s2), Above(0), "trapezoid acceleration")
          .AddVia<double>("max_angular_accel_deg_s2", lim(&L::max_angular_accel_rad_s2), Above(0),
                          "trapezoid angular acceleration", kDegToRad)
          .AddVia<double>("brake_accel_factor", lim(&L::brake_accel_factor), AtLeast(1),
                          "stop, watchdog expiry and pre-emption brake this many times harder")
          .AddVia<double>("min_velocity_timeout_s", lim(&L::min_velocity_timeout_s), Above(0),
                          "shortest watchdog a velocity command may carry")
          .AddVia<double>("max_velocity_timeout_s", lim(&L::max_velocity_timeout_s), Above(0),
                          "longest watchdog a velocity command may carry")
          .AddVia<double>("absurd_factor", lim(&L::absurd_factor), AtLeast(1),
                          "a value this many times the travel half-span (or max speed) is refused as a unit error")
          .AddVia<double>("resolution_um", own(&O::resolution_um), OpenClosed(0, 1),
                          "closed-loop resolution: targets and reported poses lie on this grid")
          .AddVia<double>("resolution_urad", own(&O::resolution_rad), OpenClosed(0, 1000), "angular resolution", 1e-6)
          .AddVia<double>("settle_time_s", own(&O::settle_time_s), InRange(0, 3600),
                          "time between the end of a profile and settled")
          .AddVia<double>("repeatability_um", own(&O::repeatability_um), InRange(0, 10),
                          "each move lands at target + N(0, σ²) per coordinate (seeded); 0: off")
          .AddVia<double>("repeatability_urad", own(&O::repeatability_rad), InRange(0, 1000), "angular repeatability",
                          1e-6)
          .AddCustom("pivot_um", "[x, y, z] within 100 mm", "pivot in top-plate coordinates",
                     [](const YAML::Node& n, O* o) {
                       const auto p = ReadVector(n, "pivot_um", 3);
                       o->pivot_um = Eigen::Vector3d(p[0], p[1], p[2]);
                     },
                     [](const O& o) {
                       std::ostringstream s;
                       s << "[" << o.pivot_um.x() << ", " << o.pivot_um.y() << ", " << o.pivot_um.z() << "]";
                       return s.str();
                     })
          .Add("seed", &O::seed, AnyNumber(), "repeatability noise seed")
          .AddCustom("time_mode", "fast | realtime", "fast: moves finish as fast as they are stepped (tests)",
                     [](const YAML::Node& n, O* o) {
                       std::string mode;
                       try {
                         mode = n.as<std::string>();
                       } catch (const YAML::Exception& e) {
                         SEMVS_THROW_UNLESS(false, "option 'time_mode': " << e.what());
                       }
                       SEMVS_THROW_UNLESS(mode == "fast" || mode == "realtime",
                                          "time_mode must be 'fast' or 'realtime', got '" << mode << "'");
                       o->time_mode = mode == "fast" ? TimeMode::kFast : TimeMode::kRealTime;
                     },
                     [](const O& o) { return std::string(ToString(o.time_mode)); })
          .AddCustom("initial_pose", "[x_um, y_um, z_um, rx_deg, ry_deg, rz_deg] inside travel", "pose at start",
                     [](const YAML::Node& n, O* o) {
                       const auto p = ReadVector(n, "initial_pose", 6);
                       o->initial_pose = {p[0], p[1], p[2], p[3] * kDegToRad, p[4] * kDegToRad, p[5] * kDegToRad};
                     },
                     [](const O& o) {
                       std::ostringstream s;
                       const Pose6& p = o.initial_pose;
                       s << "[" << p.x_um << ", " << p.y_um << ", " << p.z_um << ", " << p.rx_rad * kRadToDeg << ", "
                         << p.ry_rad * kRadToDeg << ", " << p.rz_rad * kRadToDeg << "]";
                       return s.str();
                     })
          .Rule([](const O& o) {
            std::string why;
            return o.IsValid(&why) ? std::string() : why;
          });
  return table;
}

StageOptions ReadStageOptions(const YAML::Node& node) { return StageOptionTable().Parse(node); }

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
