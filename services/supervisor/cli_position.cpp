// `semvs position-sim` and `semvs bench position`: the hybrid loop in-process.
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

namespace semvs::supervisor {
namespace {

// The law's stage sequence: [{"stage": name, "from": first iteration}, ...].
nlohmann::json StagesJson(const std::vector<StageVisit>& stages) {
  nlohmann::json j = nlohmann::json::array();
  for (const StageVisit& v : stages) j.push_back({{"stage", ToString(v.stage)}, {"from", v.first_iteration}});
  return j;
}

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
                     {"stages", StagesJson(r->stages)}, {"uses_truth", UsesTruth(o)}};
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

namespace semvs::supervisor {
namespace {

// `semvs bench position`: the figures of issue #10, in-process.
int RunBenchPosition(int argc, char** argv) {
  CLI::App app{"hybrid positioning figures: thesis scenarios, success rate, compute per iteration", "semvs bench position"};
  bool json = false, smoke = false;
  int starts = 30;
  app.add_flag("--json", json, "JSON output");
  app.add_flag("--smoke", smoke, "a short run for CI (one scenario, 2 starts, few iterations)");
  app.add_option("--starts", starts, "random starts for the success rate")->capture_default_str()->check(CLI::Range(1, 500));
  std::vector<std::string> only;
  app.add_option("--only", only, "run only these variants (by name; skips the success rate)")->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  nlohmann::json out;
  out["method"] = "in-process, the shipped loop (RunPosition over SimIo): teach at the goal, G peak about it, move "
                  "to the start offset; simulator render -> servo core (5 DoF, LM) + dfd G -> HybridStep -> the "
                  "stage core's motion model (trapezoid, settle, repeatability); ideal autofocus at the goal; "
                  "seeded noise";
  out["loop"] = RunSummary::kLoop;
  out["actuator"] = SimPositionResult::kActuator;
  out["machine"] = "this 2-core machine";
  out["scenarios"] = nlohmann::json::array();
  // The thesis experiments. Relief samples get the servo the sample's height
  // map at the goal (here the simulator's; in a lab a DFD/stereo/AFM scan or
  // the CAD model): without it the parallel model cannot see θx, θy (shown by
  // the "-no-height-map" variant, where the servo holds them).
  struct Variant {
    std::string label, scenario;
    bool use_depth, coarse;
    bool continuous = false;
    bool pose_based = false;
    // Robustness variants (issue 16): normalised laws, servo DoFs, a focus
    // change after the teach.
    bool normalize = false;
    int dof_mask = 0;
    double wd_change_mm = 0;
    bool restore_wd = true;
  };
  std::vector<Variant> variants{
      {"thesis-sem-1000x", "thesis-sem-1000x", true, true},
      {"thesis-sem-1000x-plain", "thesis-sem-1000x", true, false},
      {"thesis-sem-1000x-continuous", "thesis-sem-1000x", true, true, true},
      {"thesis-sem-1000x-pose-tracker", "thesis-sem-1000x", false, true, false, true},
      {"thesis-sem-1000x-no-height-map", "thesis-sem-1000x", false, true},
      {"thesis-sem-1000x-planar", "thesis-sem-1000x-planar", false, true},
      {"thesis-sem-noisy", "thesis-sem-noisy", true, true},
      {"thesis-optical-60x", "thesis-optical-60x", false, true},
      // Issue 16: the effects on (deploy/scenarios/robust-*.yaml), the tilted
      // and the far optical starts.
      {"drift", "robust-drift", true, true, false, false, true},
      {"brightness", "robust-brightness", true, true, false, false, true},
      {"brightness-raw", "robust-brightness", true, true, false, false, false},
      {"wd-probe", "robust-wd-probe", true, true, false, false, true, 0, 0.12, true},
      {"wd-probe-unrestored", "robust-wd-probe", true, true, false, false, true, 0, 0.12, false},
      {"low-texture", "robust-low-texture", true, true, false, false, true},
      {"optical-60x-tilt", "thesis-optical-60x-tilt", false, true},
      {"optical-60x-far-start", "thesis-optical-60x-far", false, true},
  };
  if (smoke) variants.resize(1);
  if (!only.empty()) {
    std::vector<Variant> picked;
    for (const std::string& name : only) {
      auto it = std::find_if(variants.begin(), variants.end(), [&](const Variant& v) { return v.label == name; });
      if (it == variants.end()) {
        std::fprintf(stderr, "semvs bench position: unknown variant '%s'\n", name.c_str());
        return 2;
      }
      picked.push_back(*it);
    }
    variants = picked;
  }
  double compute_sum = 0;
  int compute_n = 0;
  for (const auto& v : variants) {
    SimPositionOptions o;
    o.scenario = v.scenario;
    o.use_depth = v.use_depth;
    o.coarse = v.coarse;
    o.continuous = v.continuous;
    o.pose_based = v.pose_based;
    o.normalize = v.normalize;
    o.dof_mask = v.dof_mask;
    o.wd_change_mm = v.wd_change_mm;
    o.restore_taught_wd = v.restore_wd;
    if (smoke) o.hybrid.max_iterations = 15;
    auto r = RunSimPosition(o);
    nlohmann::json s{{"name", v.label}, {"scenario", v.scenario}, {"height_map", v.use_depth}, {"coarse", v.coarse},
                     {"mode", v.continuous ? "continuous" : "step"},
                     {"law", v.pose_based ? "pose-based (tracker x, y, rz; z by gradient)" : "hybrid (intensity + gradient)"},
                     {"normalized", v.normalize}, {"uses_truth", UsesTruth(o)}};
    if (v.wd_change_mm != 0) s["wd_change_mm"] = v.wd_change_mm, s["taught_wd_restored"] = v.restore_wd;
    if (!r.ok()) {
      s["error"] = r.status().ToString();
      s["converged"] = false;
    } else {
      s["converged"] = r->converged;
      s["outcome"] = r->final_stage;
      s["iterations"] = r->iterations;
      s["start_error"] = PoseJson(r->start_error);
      s["final_error"] = PoseJson(r->final_error);
      if (r->drift_end_um.norm() > 0) {
        s["final_error_stage_frame"] = PoseJson(r->final_error_stage);
        s["drift_end_um"] = {r->drift_end_um.x(), r->drift_end_um.y()};
      }
      s["g_peak_offset_um"] = r->g_peak_offset_um;
      s["sim_time_s"] = r->sim_time_s;
      s["compute_ms_per_iteration"] = r->compute_ms_mean;
      s["stages"] = StagesJson(r->stages);
      const ThesisFigures t = ThesisFiguresFor(v.scenario);
      if (t.present) s["thesis"] = {{"source", t.source}, {"final_error", PoseJson(t.final_error)}};
      compute_sum += r->compute_ms_mean * r->iterations;
      compute_n += r->iterations;
      if (!json)
        std::printf("%-32s %-16s %4d it %6.1f s  final %s  (%.2f ms/it)\n", v.label.c_str(), r->final_stage.c_str(),
                    r->iterations, r->sim_time_s, r->final_error.ToStringDegrees().c_str(), r->compute_ms_mean);
    }
    out["scenarios"].push_back(s);
  }
  // Success rate over seeded random starts, plain vs coarse: x-y up to 30 %
  // of the field of view, θz up to ±10°, z up to ±120 µm, tilts up to ±0.5°.
  const int n = !only.empty() ? 0 : smoke ? 2 : starts;
  const double fov_um = 512 / 4.485;  // thesis-sem-1000x at 512 px
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Pose6> starts_v;
  for (int i = 0; i < n; ++i)
    starts_v.push_back({0.3 * fov_um * u(rng), 0.3 * fov_um * u(rng), 120 * u(rng), 0.5 * kDegToRad * u(rng),
                        0.5 * kDegToRad * u(rng), 10 * kDegToRad * u(rng)});
  nlohmann::json rates;
  for (bool coarse : {false, true}) {
    int ok = 0;
    for (int i = 0; i < n; ++i) {
      SimPositionOptions o;
      o.scenario = "thesis-sem-1000x";
      o.use_depth = true;
      o.override_start = true;
      o.start_offset = starts_v[i];
      o.coarse = coarse;
      o.seed = 1000 + static_cast<uint64_t>(i);
      o.hybrid.max_iterations = smoke ? 10 : 250;
      auto r = RunSimPosition(o);
      // Success: in-plane DoFs to the figures (x, y 0.1 um, rz 0.005 deg), z within 2 um.
      const bool success = r.ok() && r->converged && std::abs(r->final_error.x_um) < 0.1 && std::abs(r->final_error.y_um) < 0.1 &&
                           std::abs(r->final_error.rz_rad) < 0.005 * kDegToRad && std::abs(r->final_error.z_um) < 2;
      ok += success;
      if (!json)
        std::fprintf(stderr, "  %s start %2d: %s\n", coarse ? "coarse" : "plain ", i,
                     r.ok() ? r->final_error.ToStringDegrees().c_str() : r.status().ToString().c_str());
    }
    if (n > 0) rates[coarse ? "coarse" : "plain"] = static_cast<double>(ok) / n;
    else rates[coarse ? "coarse" : "plain"] = nullptr;
  }
  out["success_rate"] = rates;
  out["success_starts"] = n;
  {
    SimPositionOptions so;
    so.use_depth = true;
    out["success_uses_truth"] = UsesTruth(so);
  }
  // Every truth any variant above handed its loop (the per-variant lists say which).
  std::set<std::string> all_truth;
  for (const auto& s : out["scenarios"])
    for (const auto& t : s["uses_truth"]) all_truth.insert(t.get<std::string>());
  if (n > 0) all_truth.insert("height_map");
  out["uses_truth"] = all_truth;
  out["success_criterion"] = "converged and |x|, |y| < 0.1 um, |z| < 2 um, |rz| < 0.005 deg (thesis-sem-1000x, height map given)";
  out["compute_ms_per_iteration"] = compute_n ? compute_sum / compute_n : 0;
  out["compute_target_ms"] = 10;
  out["thesis_compute_ms"] = 600;
  if (json) std::printf("%s\n", out.dump(2).c_str());
  else
    std::printf("success rate over %d starts: plain %s, coarse %s; compute %.2f ms/iteration (target 10, thesis ~600)\n",
                n, rates["plain"].dump().c_str(), rates["coarse"].dump().c_str(), out["compute_ms_per_iteration"].get<double>());
  return 0;
}

SEMVS_CLI_COMMAND("bench position", "hybrid positioning: thesis scenarios, success rate, compute per iteration",
                  RunBenchPosition);

}  // namespace
}  // namespace semvs::supervisor
