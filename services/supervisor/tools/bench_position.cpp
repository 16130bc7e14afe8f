// `semvs bench position`: the figures of issue #10 through the shipped loop,
// in-process (RunSimPosition: RunPosition over SimIo and the stage core).
// Steps: the variants (thesis and robustness scenarios) one by one, then the
// success rate over seeded random starts, then the truth summary.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <random>
#include <set>

#include "pose_json.h"
#include "report/report.h"
#include "semvs/cli/command.h"
#include "sim/sim_position.h"
#include "stages_json.h"

namespace semvs::supervisor {
namespace {

struct BenchArgs {
  bool json = false, smoke = false;
  int starts = 30;
  std::vector<std::string> only;  // variants by name (skips the success rate)
};

// One bench variant. Relief samples get the servo the sample's height map at
// the goal (here the simulator's; in a lab a DFD/stereo/AFM scan or the CAD
// model): without it the parallel model cannot see θx, θy (shown by the
// "-no-height-map" variant, where the servo holds them).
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

std::vector<Variant> AllVariants() {
  return {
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
}

// The variants this run measures (--smoke: the first; --only: those named).
Result<std::vector<Variant>> PickVariants(const BenchArgs& a) {
  std::vector<Variant> all = AllVariants();
  if (a.smoke) all.resize(1);
  if (a.only.empty()) return all;
  std::vector<Variant> picked;
  for (const std::string& name : a.only) {
    auto it = std::find_if(all.begin(), all.end(), [&](const Variant& v) { return v.label == name; });
    if (it == all.end()) return InvalidInput("unknown variant '" + name + "'");
    picked.push_back(*it);
  }
  return picked;
}

SimPositionOptions OptionsOf(const Variant& v, bool smoke) {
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
  return o;
}

// A run's figures into the variant's JSON.
void PutResult(const SimPositionResult& r, const std::string& scenario, nlohmann::json* s) {
  (*s)["converged"] = r.converged;
  (*s)["outcome"] = r.final_stage;
  (*s)["iterations"] = r.iterations;
  (*s)["start_error"] = PoseJson(r.start_error);
  (*s)["final_error"] = PoseJson(r.final_error);
  if (r.drift_end_um.norm() > 0) {
    (*s)["final_error_stage_frame"] = PoseJson(r.final_error_stage);
    (*s)["drift_end_um"] = {r.drift_end_um.x(), r.drift_end_um.y()};
  }
  (*s)["g_peak_offset_um"] = r.g_peak_offset_um;
  (*s)["g_peak_sweeps"] = r.g_peak_sweeps;
  (*s)["g_peak_brightness_change"] = r.g_peak_brightness_change;
  (*s)["optics"] = OpticsJson(r);
  (*s)["sim_time_s"] = r.sim_time_s;
  (*s)["compute_ms_per_iteration"] = r.compute_ms_mean;
  (*s)["stages"] = StagesJson(r.stages);
  const ThesisFigures t = ThesisFiguresFor(scenario);
  if (t.present) (*s)["thesis"] = {{"source", t.source}, {"final_error", PoseJson(t.final_error)}};
}

// One variant through the loop; its JSON. `compute_sum_ms`, `compute_n`: the
// compute per iteration accumulated over every run.
nlohmann::json RunVariant(const Variant& v, const BenchArgs& a, double* compute_sum_ms, int* compute_n) {
  const SimPositionOptions o = OptionsOf(v, a.smoke);
  auto r = RunSimPosition(o);
  nlohmann::json s{{"name", v.label}, {"scenario", v.scenario}, {"height_map", v.use_depth}, {"coarse", v.coarse},
                   {"mode", v.continuous ? "continuous" : "step"},
                   {"law", v.pose_based ? "pose-based (tracker x, y, rz; z by gradient)" : "hybrid (intensity + gradient)"},
                   {"normalized", v.normalize}, {"uses_truth", UsesTruth(o)}};
  if (v.wd_change_mm != 0) s["wd_change_mm"] = v.wd_change_mm, s["taught_wd_restored"] = v.restore_wd;
  if (!r.ok()) {
    s["error"] = r.status().ToString();
    s["converged"] = false;
    return s;
  }
  PutResult(*r, v.scenario, &s);
  *compute_sum_ms += r->compute_ms_mean * r->iterations;
  *compute_n += r->iterations;
  if (!a.json)
    std::printf("%-32s %-16s %4d it %6.1f s  final %s  (%.2f ms/it)\n", v.label.c_str(), r->final_stage.c_str(),
                r->iterations, r->sim_time_s, r->final_error.ToStringDegrees().c_str(), r->compute_ms_mean);
  return s;
}

// Seeded random starts: x-y up to 30 % of the field of view, θz up to ±10°,
// z up to ±120 µm, tilts up to ±0.5°.
std::vector<Pose6> RandomStarts(int n) {
  const double fov_um = 512 / 4.485;  // thesis-sem-1000x at 512 px
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Pose6> starts;
  for (int i = 0; i < n; ++i)
    starts.push_back({0.3 * fov_um * u(rng), 0.3 * fov_um * u(rng), 120 * u(rng), 0.5 * kDegToRad * u(rng),
                      0.5 * kDegToRad * u(rng), 10 * kDegToRad * u(rng)});
  return starts;
}

// Success: in-plane DoFs to the figures (x, y 0.1 um, rz 0.005 deg), z within 2 um.
bool Succeeded(const Result<SimPositionResult>& r) {
  return r.ok() && r->converged && std::abs(r->final_error.x_um) < 0.1 && std::abs(r->final_error.y_um) < 0.1 &&
         std::abs(r->final_error.rz_rad) < 0.005 * kDegToRad && std::abs(r->final_error.z_um) < 2;
}

// The success rate over `starts`, plain and coarse: {"plain": r, "coarse": r} (null without starts).
nlohmann::json SuccessRates(const std::vector<Pose6>& starts, const BenchArgs& a) {
  const int n = static_cast<int>(starts.size());
  nlohmann::json rates;
  for (bool coarse : {false, true}) {
    int ok = 0;
    for (int i = 0; i < n; ++i) {
      SimPositionOptions o;
      o.scenario = "thesis-sem-1000x";
      o.use_depth = true;
      o.override_start = true;
      o.start_offset = starts[i];
      o.coarse = coarse;
      o.seed = 1000 + static_cast<uint64_t>(i);
      o.hybrid.max_iterations = a.smoke ? 10 : 250;
      auto r = RunSimPosition(o);
      ok += Succeeded(r);
      if (!a.json)
        std::fprintf(stderr, "  %s start %2d: %s\n", coarse ? "coarse" : "plain ", i,
                     r.ok() ? r->final_error.ToStringDegrees().c_str() : r.status().ToString().c_str());
    }
    if (n > 0) rates[coarse ? "coarse" : "plain"] = static_cast<double>(ok) / n;
    else rates[coarse ? "coarse" : "plain"] = nullptr;
  }
  return rates;
}

// Every truth any run handed its loop (the per-variant lists say which).
void PutTruth(int starts, nlohmann::json* out) {
  SimPositionOptions so;
  so.use_depth = true;
  (*out)["success_uses_truth"] = UsesTruth(so);
  std::set<std::string> all_truth;
  for (const auto& s : (*out)["scenarios"])
    for (const auto& t : s["uses_truth"]) all_truth.insert(t.get<std::string>());
  if (starts > 0) all_truth.insert("height_map");
  (*out)["uses_truth"] = all_truth;
}

nlohmann::json BenchHeader() {
  nlohmann::json out;
  out["method"] = "in-process, the shipped loop (RunPosition over SimIo): teach at the goal, optics learned from "
                  "the loop's own stage sweep, G peak about it, move to the start offset; simulator render -> "
                  "servo core (5 DoF, LM) + dfd G -> HybridStep -> the stage core's motion model (trapezoid, "
                  "settle, repeatability); ideal autofocus at the goal; seeded noise";
  out["loop"] = RunSummary::kLoop;
  out["actuator"] = SimPositionResult::kActuator;
  out["machine"] = "this 2-core machine";
  out["scenarios"] = nlohmann::json::array();
  return out;
}

int RunBenchPosition(int argc, char** argv) {
  CLI::App app{"hybrid positioning figures: thesis scenarios, success rate, compute per iteration", "semvs bench position"};
  BenchArgs a;
  app.add_flag("--json", a.json, "JSON output");
  app.add_flag("--smoke", a.smoke, "a short run for CI (one scenario, 2 starts, few iterations)");
  app.add_option("--starts", a.starts, "random starts for the success rate")->capture_default_str()->check(CLI::Range(1, 500));
  app.add_option("--only", a.only, "run only these variants (by name; skips the success rate)")->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  auto variants = PickVariants(a);
  if (!variants.ok()) {
    std::fprintf(stderr, "semvs bench position: %s\n", variants.status().message().c_str());
    return 2;
  }
  nlohmann::json out = BenchHeader();
  double compute_sum = 0;
  int compute_n = 0;
  for (const auto& v : *variants) out["scenarios"].push_back(RunVariant(v, a, &compute_sum, &compute_n));
  const int n = !a.only.empty() ? 0 : a.smoke ? 2 : a.starts;
  const nlohmann::json rates = SuccessRates(RandomStarts(n), a);
  out["success_rate"] = rates;
  out["success_starts"] = n;
  PutTruth(n, &out);
  out["success_criterion"] = "converged and |x|, |y| < 0.1 um, |z| < 2 um, |rz| < 0.005 deg (thesis-sem-1000x, height map given)";
  out["compute_ms_per_iteration"] = compute_n ? compute_sum / compute_n : 0;
  out["compute_target_ms"] = 10;
  out["thesis_compute_ms"] = 600;
  if (a.json) std::printf("%s\n", out.dump(2).c_str());
  else
    std::printf("success rate over %d starts: plain %s, coarse %s; compute %.2f ms/iteration (target 10, thesis ~600)\n",
                n, rates["plain"].dump().c_str(), rates["coarse"].dump().c_str(), out["compute_ms_per_iteration"].get<double>());
  return 0;
}

SEMVS_CLI_COMMAND("bench position", "hybrid positioning: thesis scenarios, success rate, compute per iteration",
                  RunBenchPosition);

}  // namespace
}  // namespace semvs::supervisor
