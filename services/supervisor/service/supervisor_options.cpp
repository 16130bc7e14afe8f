#include "supervisor_options.h"

#include <set>

#include "semvs/common/check.h"
#include "semvs/common/yaml_options.h"

namespace semvs::supervisor {

Options ReadOptions(const YAML::Node& n) {
  Options o;
  RejectUnknownKeys(n, {"required", "mode", "report_dir", "scenario", "aperture_radius_um", "grab_retries",
                        "frame_timeout_s", "move_timeout_s", "autofocus_method", "calibration_timeout_s",
                        "velocity_timeout_periods", "report_keep_runs", "report_max_total_mb", "latency_compensation", "max_speed_um_s", "max_rate_deg_s", "max_iterations", "lambda",
                        "lambda_z", "probe_step_um", "max_z_step_um", "coupling", "teach_g_peak", "z_refine_frames", "pose_gain",
                        "teach_depth_map", "priors_note"},
                    "supervisor options");
  ReadOpt(n, "required", &o.required);
  std::string mode = ToString(o.mode);
  ReadOpt(n, "mode", &mode);
  SEMVS_THROW_UNLESS(ParseMode(mode, &o.mode), "mode must be step or continuous, not '" << mode << "'");
  ReadOpt(n, "report_dir", &o.report_dir);
  ReadOpt(n, "report_keep_runs", &o.retention.keep_runs);
  ReadOpt(n, "report_max_total_mb", &o.retention.max_total_mb);
  ReadOpt(n, "scenario", &o.scenario);
  ReadOpt(n, "aperture_radius_um", &o.aperture_radius_um);
  ReadOpt(n, "grab_retries", &o.grab_retries);
  ReadOpt(n, "frame_timeout_s", &o.frame_timeout_s);
  ReadOpt(n, "move_timeout_s", &o.move_timeout_s);
  ReadOpt(n, "autofocus_method", &o.autofocus_method);
  ReadOpt(n, "calibration_timeout_s", &o.calibration_timeout_s);
  ReadOpt(n, "velocity_timeout_periods", &o.velocity_timeout_periods);
  ReadOpt(n, "latency_compensation", &o.latency_compensation);
  ReadOpt(n, "max_speed_um_s", &o.max_speed_um_s);
  ReadOpt(n, "max_rate_deg_s", &o.max_rate_deg_s);
  ReadOpt(n, "max_iterations", &o.hybrid.max_iterations);
  ReadOpt(n, "lambda", &o.hybrid.lambda);
  ReadOpt(n, "lambda_z", &o.hybrid.lambda_z);
  ReadOpt(n, "probe_step_um", &o.hybrid.probe_step_um);
  ReadOpt(n, "max_z_step_um", &o.hybrid.max_z_step_um);
  ReadOpt(n, "coupling", &o.hybrid.coupling);
  ReadOpt(n, "teach_g_peak", &o.teach_g_peak);
  ReadOpt(n, "teach_depth_map", &o.teach_depth_map);
  SEMVS_THROW_UNLESS(o.teach_depth_map == "auto" || o.teach_depth_map == "on" || o.teach_depth_map == "off",
                     "teach_depth_map must be auto, on or off, not '" << o.teach_depth_map << "'");
  ReadOpt(n, "priors_note", &o.priors_note);
  ReadOpt(n, "pose_gain", &o.pose_gain);
  SEMVS_THROW_UNLESS(o.pose_gain > 0 && o.pose_gain <= 1, "pose_gain must be in (0, 1]");
  ReadOpt(n, "z_refine_frames", &o.hybrid.z_refine_frames);
  std::string why;
  SEMVS_THROW_UNLESS(o.hybrid.IsValid(&why), why);
  SEMVS_THROW_UNLESS(o.aperture_radius_um > 0 && o.grab_retries >= 1,
                     "aperture_radius_um and grab_retries must be positive");
  CheckDuration("frame_timeout_s", o.frame_timeout_s, 3600);
  CheckDuration("move_timeout_s", o.move_timeout_s, 3600);
  CheckDuration("calibration_timeout_s", o.calibration_timeout_s, 24 * 3600);
  static const std::set<std::string> kServices{"stage", "imaging", "servo", "dfd", "autofocus", "calibration",
                                               "tracker"};
  for (const auto& r : o.required)
    SEMVS_THROW_UNLESS(kServices.count(r), "required: unknown service '" << r
                                               << "' (known: stage, imaging, servo, dfd, autofocus, calibration, tracker)");
  CheckWritableDir("report_dir", o.report_dir);
  SEMVS_THROW_UNLESS(o.retention.IsValid(&why), why);
  SEMVS_THROW_UNLESS(o.velocity_timeout_periods >= 1.5 && o.velocity_timeout_periods <= 20,
                     "velocity_timeout_periods must lie in [1.5, 20] (the watchdog must outlive one period)");
  SEMVS_THROW_UNLESS(o.max_speed_um_s > 0 && o.max_rate_deg_s > 0, "max_speed_um_s and max_rate_deg_s must be > 0");
  return o;
}

}  // namespace semvs::supervisor
