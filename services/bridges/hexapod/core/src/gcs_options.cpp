#include <cctype>
#include <cmath>
#include <set>

#include "semvs/bridges/gcs_hexapod.h"
#include "semvs/common/yaml_options.h"

namespace semvs::bridges {
namespace {

bool Fail(std::string* why, const std::string& m) {
  if (why) *why = m;
  return false;
}

bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

bool AxisNameOk(const std::string& a) {
  if (a.empty() || a.size() > 8) return false;
  for (char c : a)
    if (!std::isalnum(static_cast<unsigned char>(c))) return false;
  return true;
}

bool NamesOk(const std::vector<std::string>& names, size_t n, const char* key, std::string* why) {
  if (names.size() != n) return Fail(why, std::string(key) + " needs " + std::to_string(n) + " names");
  std::set<std::string> seen;
  for (const std::string& a : names) {
    if (!AxisNameOk(a)) return Fail(why, std::string(key) + ": '" + a + "' is not an axis name (1-8 letters/digits)");
    if (!seen.insert(a).second) return Fail(why, std::string(key) + ": axis '" + a + "' given twice");
  }
  return true;
}

}  // namespace

bool GcsHexapodOptions::IsValid(std::string* why) const {
  if (host.empty() || host.find_first_of(" \t\n") != std::string::npos) return Fail(why, "host must be a host name or address");
  if (port < 1 || port > 65535) return Fail(why, "port must lie in [1, 65535]");
  if (!In(connect_timeout_s, 0.05, 60)) return Fail(why, "connect_timeout_s must lie in [0.05, 60] s");
  if (!In(reply_timeout_s, 0.005, 10)) return Fail(why, "reply_timeout_s must lie in [0.005, 10] s");
  if (!In(poll_hz, 1, 1000)) return Fail(why, "poll_hz must lie in [1, 1000]");
  if (!In(reconnect_interval_s, 0.05, 60)) return Fail(why, "reconnect_interval_s must lie in [0.05, 60] s");
  if (!NamesOk(axes, 6, "axes", why) || !NamesOk(pivot_axes, 3, "pivot_axes", why)) return false;
  for (const std::string& p : pivot_axes)
    for (const std::string& a : axes)
      if (p == a) return Fail(why, "pivot axis '" + p + "' is also a motion axis");
  if (!In(move_velocity, 1e-6, 1000)) return Fail(why, "move_velocity must lie in (0, 1000] (mm/s, deg/s)");
  if (!In(velocity_lead_s, 0.005, 1)) return Fail(why, "velocity_lead_s must lie in [0.005, 1] s");
  if (!In(halt_timeout_s, 0.05, 30)) return Fail(why, "halt_timeout_s must lie in [0.05, 30] s");
  if (!In(reference_timeout_s, 1, 600)) return Fail(why, "reference_timeout_s must lie in [1, 600] s");
  std::string stage_why;
  if (!stage.IsValid(&stage_why)) return Fail(why, "limits: " + stage_why);
  return true;
}

GcsHexapodOptions ReadGcsHexapodOptions(const YAML::Node& node) {
  GcsHexapodOptions o;
  o.stage.repeatability_um = 0;  // the controller lands where it lands: nothing is drawn
  o.stage.repeatability_rad = 0;
  if (!node || node.IsNull()) return o;
  SEMVS_THROW_UNLESS(node.IsMap(), "gcs options must be a map");
  RejectUnknownKeys(node,
                    {"host", "port", "connect_timeout_s", "reply_timeout_s", "poll_hz", "reconnect_interval_s", "axes",
                     "pivot_axes", "set_pivot", "move_velocity", "velocity_lead_s", "halt_timeout_s", "enable_servo",
                     "reference_on_start", "reference_timeout_s", "limits"},
                    "gcs options");
  ReadOpt(node, "host", &o.host);
  ReadOpt(node, "port", &o.port);
  ReadOpt(node, "connect_timeout_s", &o.connect_timeout_s);
  ReadOpt(node, "reply_timeout_s", &o.reply_timeout_s);
  ReadOpt(node, "poll_hz", &o.poll_hz);
  ReadOpt(node, "reconnect_interval_s", &o.reconnect_interval_s);
  ReadOpt(node, "axes", &o.axes);
  ReadOpt(node, "pivot_axes", &o.pivot_axes);
  ReadOpt(node, "set_pivot", &o.set_pivot);
  ReadOpt(node, "move_velocity", &o.move_velocity);
  ReadOpt(node, "velocity_lead_s", &o.velocity_lead_s);
  ReadOpt(node, "halt_timeout_s", &o.halt_timeout_s);
  ReadOpt(node, "enable_servo", &o.enable_servo);
  ReadOpt(node, "reference_on_start", &o.reference_on_start);
  ReadOpt(node, "reference_timeout_s", &o.reference_timeout_s);
  if (const YAML::Node limits = node["limits"]) {
    for (const char* k : {"time_mode", "repeatability_um", "repeatability_urad", "seed", "initial_pose", "settle_time_s"})
      SEMVS_THROW_UNLESS(!limits[k], "gcs options limits." << k << " is a simulator option; the controller decides it");
    o.stage = stage::ReadStageOptions(limits);
    o.stage.repeatability_um = 0;
    o.stage.repeatability_rad = 0;
  }
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), "gcs options: " << why);
  return o;
}

}  // namespace semvs::bridges
