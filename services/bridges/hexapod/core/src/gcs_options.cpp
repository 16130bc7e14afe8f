#include <cctype>
#include <cmath>
#include <set>

#include "semvs/bridges/gcs_hexapod.h"
#include "semvs/common/option_table.h"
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

const OptionTable<GcsHexapodOptions>& GcsHexapodOptionTable() {
  using O = GcsHexapodOptions;
  auto names = [](std::vector<std::string> O::*m, const char* key) {
    return [m, key](const YAML::Node& n, O* o) {
      try {
        o->*m = n.as<std::vector<std::string>>();
      } catch (const YAML::Exception& e) {
        SEMVS_THROW_UNLESS(false, "option '" << key << "': " << e.what());
      }
    };
  };
  auto show = [](std::vector<std::string> O::*m) {
    return [m](const O& o) {
      std::string s = "[";
      for (size_t i = 0; i < (o.*m).size(); ++i) s += (i ? ", " : "") + (o.*m)[i];
      return s + "]";
    };
  };
  static const auto table =
      OptionTable<O>("gcs options")
          .Add("host", &O::host, "a host name or address",
               [](const std::string& h) {
                 return h.empty() || h.find_first_of(" \t\n") != std::string::npos
                            ? std::string("host must be a host name or address")
                            : std::string();
               },
               "controller address or name")
          .Add("port", &O::port, InRange(1, 65535), "TCP port")
          .Add("connect_timeout_s", &O::connect_timeout_s, InRange(0.05, 60), "blocking connect at start, and each reconnect attempt")
          .Add("reply_timeout_s", &O::reply_timeout_s, InRange(0.005, 10), "a reply later than this = the link is lost")
          .Add("poll_hz", &O::poll_hz, InRange(1, 1000), "POS? / #5 / ERR? rate when idle or moving point-to-point (every tick during velocity motion)")
          .Add("reconnect_interval_s", &O::reconnect_interval_s, InRange(0.05, 60), "between reconnect attempts")
          .AddCustom("axes", "6 axis names (1-8 letters/digits)", "the controller's names of x, y, z, rx, ry, rz (six distinct)",
                     names(&O::axes, "axes"), show(&O::axes))
          .AddCustom("pivot_axes", "3 axis names", "the pivot coordinates of `SPI` (not motion axes)", names(&O::pivot_axes, "pivot_axes"),
                     show(&O::pivot_axes))
          .Add("set_pivot", &O::set_pivot, "send `SPI` with `limits.pivot_um` at connect")
          .Add("move_velocity", &O::move_velocity, OpenClosed(0, 1000),
               "`VLS` for point-to-point moves (mm/s; deg/s for rotations)")
          .Add("velocity_lead_s", &O::velocity_lead_s, InRange(0.005, 1), "velocity mode: how far each `MOV` target leads the commanded path")
          .Add("halt_timeout_s", &O::halt_timeout_s, InRange(0.05, 30), "still moving this long after `HLT`: `STP`; off target this long after motion: ABORTED")
          .Add("enable_servo", &O::enable_servo, "`SVO <axes> 1` at connect if `SVO?` reports a servo off")
          .Add("reference_on_start", &O::reference_on_start, "`FRF` at connect if `FRF?` reports unreferenced — **referencing moves the stage**, so it is opt-in; otherwise the bridge refuses to start and says so")
          .Add("reference_timeout_s", &O::reference_timeout_s, InRange(1, 600), "`FRF` must finish (`#7` ready) within this")
          .AddCustom("limits", "the stage keys of docs/stage.md (`sim.` there) but the simulator-only ones",
                     "what `Validate()` uses: `travel`, speeds, accelerations, watchdog bounds, `absurd_factor`, `resolution_um`/`_urad`, `pivot_um`; simulator-only keys (`time_mode`, `repeatability_*`, `seed`, `initial_pose`, `settle_time_s`) are refused",
                     [](const YAML::Node& limits, O* o) {
                       // A scalar or a list here threw YAML::BadSubscript at limits[k] (fuzz target option_tables).
                       SEMVS_THROW_UNLESS(limits.IsMap(), "gcs options limits must be a map of stage keys");
                       for (const char* k :
                            {"time_mode", "repeatability_um", "repeatability_urad", "seed", "initial_pose", "settle_time_s"})
                         SEMVS_THROW_UNLESS(!limits[k],
                                            "gcs options limits." << k << " is a simulator option; the controller decides it");
                       o->stage = stage::ReadStageOptions(limits);
                       o->stage.repeatability_um = 0;  // the controller lands where it lands: nothing is drawn
                       o->stage.repeatability_rad = 0;
                     },
                     [](const O&) { return std::string("Table 5.1"); })
          .Rule([](const O& o) {
            std::string why;
            return o.IsValid(&why) ? std::string() : why;
          });
  return table;
}

GcsHexapodOptions DefaultGcsHexapodOptions() {
  GcsHexapodOptions o;
  o.stage.repeatability_um = 0;  // the controller lands where it lands: nothing is drawn
  o.stage.repeatability_rad = 0;
  return o;
}

GcsHexapodOptions ReadGcsHexapodOptions(const YAML::Node& node) {
  return GcsHexapodOptionTable().ParseOver(node, DefaultGcsHexapodOptions());
}

}  // namespace semvs::bridges
