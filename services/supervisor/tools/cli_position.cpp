// `semvs position-sim`: the hybrid loop in-process, one run (bench_position.cpp: the figures).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <set>

#include "pose_json.h"
#include "semvs/cli/command.h"
#include "report/report.h"
#include "sim/sim_position.h"
#include "stages_json.h"

namespace semvs::supervisor {
namespace {

int RunPositionSim(int argc, char** argv) {
  CLI::App app{"hybrid 6-DoF positioning against the simulator, in-process (no DDS)", "semvs position-sim"};
  SimPositionOptions o;
  std::string start;
  bool json = false;
  std::string out_dir;
  app.add_option("--scenario", o.scenario, "scenario name")->capture_default_str();
  app.add_option("--out", out_dir, "write the run report (HTML, plots, CSV, images) into this folder");
  app.add_option("--start", start, "start offset from the goal: x_um,y_um,z_um,rx_deg,ry_deg,rz_deg");
  app.add_flag("--coarse", o.coarse, "coarse alignment before the fine servo");
  app.add_flag("--pose-based", o.pose_based, "x, y, rz from the tracker's pose (ZNCC template tracking), z by gradient");
  app.add_flag("--continuous", o.continuous, "continuous mode: velocity streaming, frames scanned while moving");
  app.add_flag("--use-depth", o.use_depth, "give the servo the sample's height map (relief: tilt becomes observable)");
  app.add_flag("--normalize", o.normalize, "normalised laws: intensities matched to the desired mean/std, G per unit variance");
  app.add_option("--wd-change-mm", o.wd_change_mm, "focus change after the teach (mm of WD)")->capture_default_str();
  app.add_flag("--keep-wd-change", [&](int64_t) { o.restore_taught_wd = false; },
               "leave the focus change in place (default: the taught WD is restored before the run)");
  app.add_option("--seed", o.seed, "noise seed")->capture_default_str();
  app.add_option("--max-iterations", o.hybrid.max_iterations)->capture_default_str();
  app.add_flag("--json", json, "JSON output");
  CLI11_PARSE(app, argc, argv);
  if (!start.empty()) {
    o.override_start = true;
    o.start_offset = Pose6::ParseCliDegrees(start);
  }
  if (!out_dir.empty()) o.snapshot_every = -1;
  const auto t0 = std::chrono::steady_clock::now();
  auto r = RunSimPosition(o);
  if (!r.ok()) {
    std::fprintf(stderr, "semvs position-sim: %s\n", r.status().ToString().c_str());
    return 1;
  }
  std::string report_path;
  if (!out_dir.empty()) {
    RunReport rep;
    rep.title = "semvs hybrid 6-DoF positioning (in-process)";
    rep.scenario = o.scenario;
    rep.converged = r->converged;
    rep.outcome = r->final_stage;
    rep.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rep.history = r->history;
    rep.initial = r->initial;
    rep.desired = r->desired;
    rep.error_images = r->error_images;
    rep.thesis = ThesisFiguresFor(o.scenario);
    char cfg[512];
    std::snprintf(cfg, sizeof cfg,
                  "scenario: %s\nmode: %s\nlaw: %s\ncoarse: %s\nheight_map: %s\nseed: %llu\nmax_iterations: %d\n"
                  "g_peak_offset_um: %.4f\nsim_time_s: %.2f\n",
                  o.scenario.c_str(), o.continuous ? "continuous" : "step", o.pose_based ? "pose-based" : "hybrid",
                  o.coarse ? "true" : "false", o.use_depth ? "true" : "false",
                  static_cast<unsigned long long>(o.seed), o.hybrid.max_iterations, r->g_peak_offset_um, r->sim_time_s);
    rep.config_yaml = cfg;
    auto index = WriteReport(rep, out_dir);
    if (!index.ok()) {
      std::fprintf(stderr, "semvs position-sim: report: %s\n", index.status().ToString().c_str());
      return 1;
    }
    report_path = *index;
  }
  if (json) {
    nlohmann::json j{{"converged", r->converged}, {"stage", r->final_stage}, {"iterations", r->iterations},
                     {"final_error", PoseJson(r->final_error)}, {"final_error_stage_frame", PoseJson(r->final_error_stage)}, {"compute_ms_per_iteration", r->compute_ms_mean},
                     {"g_peak_offset_um", r->g_peak_offset_um}, {"sim_time_s", r->sim_time_s},
                     {"report", report_path}, {"loop", RunSummary::kLoop}, {"actuator", SimPositionResult::kActuator},
                     {"stages", StagesJson(r->stages)}, {"uses_truth", UsesTruth(o)},
                     {"optics", OpticsJson(*r)}};
    if (o.continuous) j["loop_period_s"] = r->period_s;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    for (const auto& h : r->history)
      std::printf("%3d %-30s e/px %6.2f G %8.1f/%8.1f  err %s\n", h.iteration, h.stage.c_str(), h.error_mean_abs, h.g,
                  h.g_desired, h.error.ToStringDegrees().c_str());
    std::printf("%s after %d iterations (%.1f s of simulated lab time); final error %s; compute %.2f ms/iteration; "
                "G peaks %.2f um from the goal (teach)\n",
                r->final_stage.c_str(), r->iterations, r->sim_time_s, r->final_error.ToStringDegrees().c_str(),
                r->compute_ms_mean, r->g_peak_offset_um);
    if (!report_path.empty()) std::printf("report: %s\n", report_path.c_str());
  }
  return r->converged ? 0 : 1;
}

SEMVS_CLI_COMMAND("position-sim", "hybrid 6-DoF positioning against the simulator, in-process", RunPositionSim);

}  // namespace
}  // namespace semvs::supervisor
