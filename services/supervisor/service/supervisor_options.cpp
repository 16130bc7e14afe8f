#include "supervisor_options.h"

#include <set>

#include "semvs/common/check.h"
#include "semvs/common/yaml_options.h"

namespace semvs {
namespace supervisor {
namespace {

using O = Options;

// A wait in seconds (CheckDuration's rule and words).
Allowed Duration(double max_s) {
  return {"a duration in (0, " + BoundText(max_s) + "] s", [max_s](double v) { return v > 0 && v <= max_s; }};
}

std::string KnownServices(const O& o) {
  static const std::set<std::string> kServices{"stage", "imaging", "servo", "dfd", "autofocus", "calibration",
                                               "tracker"};
  for (const auto& r : o.required)
    if (!kServices.count(r))
      return "required: unknown service '" + r + "' (known: stage, imaging, servo, dfd, autofocus, calibration, tracker)";
  return "";
}

std::string WritableDir(const std::string& path) {
  try {
    CheckWritableDir("report_dir", path);
    return "";
  } catch (const std::exception& e) {
    return e.what();
  }
}

template <typename V>
std::function<V&(O&)> Hybrid(V HybridOptions::*m) {
  return [m](O& o) -> V& { return o.hybrid.*m; };
}

}  // namespace

const OptionTable<Options>& OptionsTable() {
  static const auto table =
      OptionTable<O>("supervisor options")
          .AddCustom("required", "list of stage, imaging, servo, dfd, autofocus, calibration, tracker",
                     "services that must be healthy before a run (unknown names refused)",
                     [](const YAML::Node& n, O* o) { o->required = n.as<std::vector<std::string>>(); },
                     [](const O& o) {
                       std::string s = "[";
                       for (size_t i = 0; i < o.required.size(); ++i) s += (i ? ", " : "") + o.required[i];
                       return s + "]";
                     })
          .AddCustom("mode", "step | continuous", "the loop's mode when a request leaves it UNSET",
                     [](const YAML::Node& n, O* o) {
                       const std::string m = n.as<std::string>();
                       SEMVS_THROW_UNLESS(ParseMode(m, &o->mode), "mode must be step or continuous, not '" << m << "'");
                     },
                     [](const O& o) { return std::string(ToString(o.mode)); })
          .Add("report_dir", &O::report_dir, "a writable directory", WritableDir,
               "run reports go to <report_dir>/run-N/, N one above the highest there (checked writable at start)")
          .AddVia<int>("report_keep_runs", [](O& o) -> int& { return o.retention.keep_runs; }, AtLeast(1),
                       "retention: newest run-N folders kept after each run")
          .AddVia<double>("report_max_total_mb", [](O& o) -> double& { return o.retention.max_total_mb; }, Above(0),
                          "retention: at most this many MB of reports (the newest run is always kept)")
          .Add("scenario", &O::scenario, "any text", nullptr,
               "label for the report; selects the thesis figures shown beside ours")
          .Add("aperture_radius_um", &O::aperture_radius_um, AtLeast(0),
               "a lab-measured aperture radius (depth of field, eq. 1.2), used only when dfd has no learned optics "
               "on rt/semvs/dfd/model; 0: none (a G-peak teach without learned optics is refused)")
          .Add("teach_learn_optics", &O::teach_learn_optics, OneOf{{"auto", "on", "off"}},
               "teach asks dfd for a training sweep that learns the optics when none are on rt/semvs/dfd/model "
               "(auto: when dfd runs; on: refused without dfd; off: never)")
          .Add("optics_sweep_half_um", &O::optics_sweep_half_um, OpenClosed(0, 5000),
               "the optics training sweep: +- this about the goal (stage z)")
          .Add("optics_sweep_frames", &O::optics_sweep_frames, InRange(11, 201), "frames of the optics training sweep")
          .AddVia<int>("max_iterations", Hybrid(&HybridOptions::max_iterations), InRange(1, 100000),
                       "iteration limit (a request's max_iterations > 0 overrides it)")
          .AddVia<double>("lambda", Hybrid(&HybridOptions::lambda), OpenClosed(0, 2), "in-plane gain")
          .AddVia<double>("lambda_z", Hybrid(&HybridOptions::lambda_z), OpenClosed(0, 2), "z gain (eq. 5.11)")
          .AddVia<double>("probe_step_um", Hybrid(&HybridOptions::probe_step_um), AtLeast(0),
                          "first z step; 0: 0.3 x the depth of field")
          .AddVia<double>("max_z_step_um", Hybrid(&HybridOptions::max_z_step_um), AtLeast(0),
                          "clamp of one z step; 0: 1.2 x the depth of field")
          .AddCustom("coupling", "true | false", "eq. 5.13 term",
                     [](const YAML::Node& n, O* o) { o->hybrid.coupling = n.as<bool>(); },
                     [](const O& o) { return std::string(o.hybrid.coupling ? "true" : "false"); })
          .AddVia<int>("z_refine_frames", Hybrid(&HybridOptions::z_refine_frames), InRange(0, 20),
                       "frames per slot of the final z refinement (0: off)")
          .Add("teach_g_peak", &O::teach_g_peak,
               "teach samples G about the goal to find where it peaks (the law aims at peak - offset)")
          .Add("teach_depth_map", &O::teach_depth_map, OneOf{{"auto", "on", "off"}},
               "teach measures the goal's height map with dfd (auto: when dfd runs and the servo takes maps from "
               "the topic; on: always; off: never)")
          .Add("priors_note", &O::priors_note, "any text", nullptr, "a note shown with the report's priors")
          .Add("pose_gain", &O::pose_gain, OpenClosed(0, 1), "pose law: step = -gain x pose error (x, y, rz)")
          .Add("grab_retries", &O::grab_retries, InRange(1, 100),
               "frames taken in all for one step: again when the frame's stage pose is stale or an output of it "
               "does not come within output_wait_s")
          .Add("output_wait_s", &O::output_wait_s, Duration(3600),
               "wait for a frame's servo, dfd and tracker outputs before taking a new frame (the last attempt waits "
               "frame_timeout_s)")
          .Add("frame_timeout_s", &O::frame_timeout_s, Duration(3600), "wait for one frame (and its analyses)")
          .Add("move_timeout_s", &O::move_timeout_s, Duration(3600), "wait for one stage move to settle")
          .Add("autofocus_method", &O::autofocus_method, OneOf{{"closed-loop", "search", "brent", "model"}},
               "SUP_AUTOFOCUS: the method asked of semvs-autofocus (docs/autofocus.md)")
          .Add("calibration_timeout_s", &O::calibration_timeout_s, Duration(24 * 3600),
               "SUP_CALIBRATE: the whole calibration run")
          .Add("velocity_timeout_periods", &O::velocity_timeout_periods, InRange(1.5, 20),
               "continuous: the stage's velocity watchdog, in loop periods (it must outlive one period)")
          .Add("latency_compensation", &O::latency_compensation,
               "continuous: aim each velocity from the stage's current pose")
          .Add("max_speed_um_s", &O::max_speed_um_s, OpenClosed(0, 2000), "continuous: translation rate limit")
          .Add("max_rate_deg_s", &O::max_rate_deg_s, OpenClosed(0, 10), "continuous: rotation rate limit")
          .Rule(KnownServices)
          .Rule([](const O& o) {
            std::string why;
            return o.hybrid.IsValid(&why) ? "" : why;
          })
          .Rule([](const O& o) {
            std::string why;
            return o.retention.IsValid(&why) ? "" : why;
          });
  return table;
}

bool Options::IsValid(std::string* why) const { return OptionsTable().Validate(*this, why); }

}  // namespace supervisor

OptionDoc OptionDocOf_supervisor() {
  return {"supervisor", "docs/supervisor.md", supervisor::OptionsTable().Markdown()};
}

}  // namespace semvs
