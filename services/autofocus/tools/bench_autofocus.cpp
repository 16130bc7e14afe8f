// `semvs bench autofocus`: every autofocus method in-process against the
// simulator, on the same scenes, magnifications (thesis Tables 6.2–6.5:
// 300–1200x on the chessboard rig, 100–400x on the membrane) and two scan
// speeds (0.72 and 0.18 us/pixel), several seeded starts each.
//
// No optics given (issue 15): per condition the depth of field is learned
// from a working-distance sweep of the simulated column at the goal pose
// (LearnDepthOfFieldByWdSweep: blur matched against the sharpest frame), and
// every method runs with that D and with the lens hysteresis learned from the
// same sweep run down as well as up (h = focus seen ascending − descending).
// The JSON lists any truth input under "uses_truth" (empty).
//
// Truth (the yardstick only): W* = Microscope::InFocusWorkingDistanceMm at the run's stage pose
// (the stage z is drawn per run so W* does not sit on a search grid), error =
// |W_e − W*| where W_e is the effective focus the column ends at, through the
// simulator's own lens hysteresis (StepLensHysteresis). Time = simulated
// acquisition time (ColumnState::FrameTimeS per image) + measured compute
// time of the core's Step calls (rendering time excluded).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "semvs/autofocus/autofocus.h"
#include "semvs/autofocus/optics_sweep.h"
#include "semvs/cli/command.h"
#include "semvs/common/check.h"
#include "semvs/imaging/sim.h"

namespace semvs::autofocus {
namespace {

struct MethodSpec {
  std::string name;
  Method method;
  bool compensate_hysteresis;  // with the learned hysteresis, or none
};

// What the column told the benchmark about itself, learned per condition.
struct LearnedColumn {
  LearnedDepthOfField dof;
  double hysteresis_um = 0;   // learned full width (≥ 0)
  int frames = 0;             // images both sweeps took
  double true_dof_um = 0;     // yardstick only: reported, never used
  double true_hysteresis_um = 0;
};

struct Condition {
  std::string sample;     // "sample-1 (rig)" ...
  std::string scenario;
  double magnification;
  double dwell_us;
};

struct RunResult {
  int images = 0;
  double time_s = 0;
  double error_um = 0;
  double error_dof = 0;
  double confidence = 0;
  Outcome outcome = Outcome::kRunning;
  std::string stop;  // first two words of the core's final message
};

struct Config {
  int starts = 4;
  uint64_t seed = 1;
  double hysteresis_um = 20;
  double range_half_mm = 1.0;
  double stage_z_spread_um = 300;
  double success_dof = 0.25;
  int width = 512;
  int threads = 2;
  std::vector<std::string> methods;   // empty: all; else only these (targets then partial)
  std::vector<double> magnifications; // empty: all conditions; else only these magnifications
};

RunResult RunOne(const sim::Microscope& scope, const Condition& c, const MethodSpec& m,
                 const Config& cfg, int start_index, const LearnedColumn& learned) {
  // Per-run draws, identical for every method (same seed): stage z and start WD.
  std::mt19937_64 rng(cfg.seed * 1000003ULL + start_index * 7919ULL +
                      static_cast<uint64_t>(c.magnification * 13 + c.dwell_us * 1000));
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Pose6 pose = scope.scenario().goal_pose;
  pose.z_um += cfg.stage_z_spread_um * uni(rng);
  const double w_true = scope.InFocusWorkingDistanceMm(pose);
  const double nominal = scope.scenario().column.working_distance_mm;
  const double wd_min = nominal - cfg.range_half_mm, wd_max = nominal + cfg.range_half_mm;
  const double start = nominal + 0.8 * cfg.range_half_mm * uni(rng);

  sim::ColumnState column = scope.scenario().column;
  column.magnification = c.magnification;
  column.dwell_time_us = c.dwell_us;
  column.width = column.height = cfg.width;
  column.working_distance_mm = w_true;
  const double dof_um = scope.DepthOfFieldUm(column);  // yardstick of the error only

  Options o;
  o.method = m.method;
  o.wd_min_mm = wd_min;
  o.wd_max_mm = wd_max;
  o.depth_of_field_um = learned.dof.DepthOfFieldUmAt(start, 1.0 / column.PixelsPerUm());
  o.hysteresis_um = m.compensate_hysteresis ? learned.hysteresis_um : 0.0;
  const Autofocus af = Autofocus::Create(o).value();

  sim::LensHysteresisState lens;
  lens = sim::StepLensHysteresis(start, cfg.hysteresis_um, lens);
  // Some history before the run: the column came down to the start WD.
  lens = sim::StepLensHysteresis(start + 0.05, cfg.hysteresis_um, lens);
  lens = sim::StepLensHysteresis(start, cfg.hysteresis_um, lens);

  double compute_s = 0, acquire_s = 0;
  const auto t0 = std::chrono::steady_clock::now();
  StepOutput out = af.Start(start);
  compute_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  uint64_t frame_seed = rng();
  while (out.command.kind == Command::kAcquire) {
    for (double wd : out.command.wd_mm) lens = sim::StepLensHysteresis(wd, cfg.hysteresis_um, lens);
    column.working_distance_mm = lens.effective_wd_mm;
    const sim::SimImage img = scope.Render(pose, column, frame_seed++, acquire_s);
    acquire_s += column.FrameTimeS();
    const auto t1 = std::chrono::steady_clock::now();
    out = af.Step(img.frame, out.state);
    compute_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  }
  for (double wd : out.command.wd_mm) lens = sim::StepLensHysteresis(wd, cfg.hysteresis_um, lens);

  RunResult r;
  r.images = out.state.images;
  r.time_s = acquire_s + compute_s;
  r.error_um = std::abs(lens.effective_wd_mm - w_true) * 1e3;
  r.error_dof = r.error_um / dof_um;
  r.confidence = out.state.confidence;
  r.outcome = out.state.outcome;
  std::istringstream words(out.state.message);
  std::string w1, w2;
  words >> w1 >> w2;
  r.stop = w1 + " " + w2;
  return r;
}

// The column's D and hysteresis from its own sweeps at the goal pose
// (coarse up, fine up, fine down: LearnDepthOfFieldByWdSweep). Frames render through the
// simulator's lens hysteresis, as every other frame of the benchmark.
LearnedColumn LearnColumn(const sim::Microscope& scope, const Condition& c, const Config& cfg) {
  sim::ColumnState column = scope.scenario().column;
  column.magnification = c.magnification;
  column.dwell_time_us = c.dwell_us;
  column.width = column.height = cfg.width;
  const double nominal = column.working_distance_mm;
  sim::LensHysteresisState lens;
  lens = sim::StepLensHysteresis(nominal - cfg.range_half_mm - 0.05, cfg.hysteresis_um, lens);
  uint64_t seed = cfg.seed * 7777 + static_cast<uint64_t>(c.magnification * 13 + c.dwell_us * 1000);
  double t_s = 0;
  int frames = 0;
  const auto grab_at = [&](double wd_mm) -> Result<Frame> {
    lens = sim::StepLensHysteresis(wd_mm, cfg.hysteresis_um, lens);
    column.working_distance_mm = lens.effective_wd_mm;
    const sim::SimImage img = scope.Render(scope.scenario().goal_pose, column, seed++, t_s);
    t_s += column.FrameTimeS();
    ++frames;
    return img.frame;
  };
  LearnedColumn out;
  auto up = LearnDepthOfFieldByWdSweep(grab_at, nominal - cfg.range_half_mm, nominal + cfg.range_half_mm);
  SEMVS_THROW_UNLESS(up.ok(), "learning the depth of field: " << up.status().message());
  out.dof = *up;
  out.hysteresis_um = up->hysteresis_um;
  out.frames = frames;
  column.working_distance_mm = nominal;
  out.true_dof_um = scope.DepthOfFieldUm(column);
  out.true_hysteresis_um = cfg.hysteresis_um;
  return out;
}

struct Stats {
  double images = 0, time_s = 0, error_um = 0, error_dof = 0, confidence = 0, success = 0;
  double images_max = 0, error_dof_max = 0;
  int n = 0;
  std::map<std::string, int> stops;
  void Add(const RunResult& r, double success_dof) {
    images += r.images;
    time_s += r.time_s;
    error_um += r.error_um;
    error_dof += r.error_dof;
    confidence += r.confidence;
    success += (r.outcome == Outcome::kConverged && r.error_dof <= success_dof) ? 1 : 0;
    images_max = std::max<double>(images_max, r.images);
    error_dof_max = std::max(error_dof_max, r.error_dof);
    ++stops[r.stop];
    ++n;
  }
  nlohmann::json Json(const std::string& name) const {
    const double k = n > 0 ? 1.0 / n : 0;
    return {{"name", name},           {"runs", n},
            {"images_mean", images * k}, {"images_max", images_max},
            {"time_s_mean", time_s * k},  {"error_um_mean", error_um * k},
            {"error_dof_mean", error_dof * k}, {"error_dof_max", error_dof_max},
            {"confidence_mean", confidence * k}, {"success_rate", success * k},
            {"stop_reasons", stops}};
  }
};

// Parses the command line into cfg; -1 to go on, else the exit code.
int ParseBenchArgs(int argc, char** argv, Config* cfg, bool* json, bool* smoke) {
  CLI::App app{"Autofocus benchmark: closed loop vs search, Brent, model fit on the simulator"};
  app.add_flag("--json", *json, "print JSON");
  app.add_flag("--smoke", *smoke, "a run of a few seconds (1 condition, 1 start, 256 px)");
  app.add_option("--starts", cfg->starts, "seeded starts per condition")->check(CLI::Range(1, 100));
  app.add_option("--seed", cfg->seed, "base seed");
  app.add_option("--hysteresis-um", cfg->hysteresis_um, "lens hysteresis of the simulated column (full width)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--range-mm", cfg->range_half_mm, "half-width of the WD range around the nominal WD")
      ->check(CLI::Range(0.1, 5.0));
  app.add_option("--width", cfg->width, "frame width = height (px)")->check(CLI::Range(64, 2048));
  app.add_option("--threads", cfg->threads, "worker threads")->check(CLI::Range(1, 16));
  app.add_option("--methods", cfg->methods,
                 "only these methods (closed-loop, search, search-uncompensated, brent, model); the targets "
                 "need closed-loop and both searches")
      ->delimiter(',');
  app.add_option("--magnifications", cfg->magnifications, "only the conditions at these magnifications")
      ->delimiter(',');
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return -1;
}

// Tables 6.2–6.5: the rig at 300–1200x and the membrane at 100–400x, two
// scan speeds; the smoke run keeps one condition, one start, 256 px.
std::vector<Condition> MakeConditions(bool smoke, Config* cfg) {
  std::vector<Condition> conditions;
  for (double dwell : {0.72, 0.18}) {
    for (double mag : {300, 600, 900, 1200}) conditions.push_back({"sample-1", "calibration-rig", mag, dwell});
    for (double mag : {100, 200, 300, 400}) conditions.push_back({"sample-2", "thesis-sem-1000x", mag, dwell});
  }
  if (smoke) {
    conditions = {{"sample-1", "calibration-rig", 1200, 0.72}};
    cfg->starts = 1;
    cfg->width = 256;
  }
  if (!cfg->magnifications.empty())
    std::erase_if(conditions, [&](const Condition& c) {
      return std::find(cfg->magnifications.begin(), cfg->magnifications.end(), c.magnification) ==
             cfg->magnifications.end();
    });
  return conditions;
}

using Scopes = std::map<std::string, std::shared_ptr<sim::Microscope>>;

Scopes LoadScopes(const std::vector<Condition>& conditions, const Config& cfg) {
  Scopes scopes;
  for (const Condition& c : conditions) {
    if (scopes.count(c.scenario)) continue;
    sim::Scenario sc = sim::LoadScenario(c.scenario);
    sc.physics.lens_hysteresis_um = cfg.hysteresis_um;
    scopes[c.scenario] = std::make_shared<sim::Microscope>(sc);
  }
  return scopes;
}

struct Job { size_t cond, method; int start; };

// Every (condition, method, start) on cfg.threads workers; throws the last
// error any run raised.
std::vector<RunResult> RunJobs(const std::vector<Job>& jobs, const Scopes& scopes,
                               const std::vector<Condition>& conditions, const std::vector<MethodSpec>& methods,
                               const std::vector<LearnedColumn>& learned, const Config& cfg) {
  std::vector<RunResult> results(jobs.size());
  std::atomic<size_t> next{0};
  std::mutex err_mu;
  std::string error;
  auto worker = [&] {
    for (size_t i; (i = next++) < jobs.size();) {
      const Job& j = jobs[i];
      try {
        results[i] = RunOne(*scopes.at(conditions[j.cond].scenario), conditions[j.cond], methods[j.method], cfg,
                            j.start, learned[j.cond]);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(err_mu);
        error = e.what();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < cfg.threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  SEMVS_THROW_UNLESS(error.empty(), error);
  return results;
}

// Per condition: the true and learned optics and each method's statistics.
nlohmann::json ConditionJson(const Condition& c, const sim::Microscope& scope, const LearnedColumn& l,
                             const std::vector<MethodSpec>& methods, const std::vector<Stats>& per,
                             const Config& cfg) {
  sim::ColumnState col = scope.scenario().column;
  col.magnification = c.magnification;
  col.width = col.height = cfg.width;
  nlohmann::json jc = {{"sample", c.sample},
                       {"scenario", c.scenario},
                       {"magnification", c.magnification},
                       {"dwell_us", c.dwell_us},
                       {"dof_um", scope.DepthOfFieldUm(col)},
                       {"learned_dof_um", l.dof.DepthOfFieldUmAt(col.working_distance_mm, 1.0 / col.PixelsPerUm())},
                       {"learned_dof_std_um", l.dof.depth_of_field_std_um},
                       {"learned_aperture_um", l.dof.aperture_radius_um},
                       {"true_aperture_um", scope.scenario().physics.aperture_radius_um},
                       {"learned_hysteresis_um", l.hysteresis_um},
                       {"learned_hysteresis_std_um", l.dof.hysteresis_std_um},
                       {"learning_frames", l.frames}};
  for (size_t m = 0; m < methods.size(); ++m) jc["methods"].push_back(per[m].Json(methods[m].name));
  return jc;
}

// The targets, checked on the measured figures (method 0 is the
// closed loop, 1 and 2 the searches).
nlohmann::json TargetsJson(const std::vector<MethodSpec>& methods, const std::vector<Stats>& overall,
                           const std::vector<std::vector<Stats>>& per) {
  const auto index = [&](const std::string& name) {
    for (size_t m = 0; m < methods.size(); ++m)
      if (methods[m].name == name) return static_cast<int>(m);
    return -1;
  };
  const int icl = index("closed-loop"), is = index("search"), isu = index("search-uncompensated");
  if (icl != 0 || is < 0 || isu < 0) return nullptr;  // a partial run (--methods): no targets
  const Stats& cl = overall[0];
  double worst_cond_err = 0, worst_cond_images = 0;
  for (const auto& pc : per) {
    worst_cond_err = std::max(worst_cond_err, pc[0].error_dof / std::max(1, pc[0].n));
    worst_cond_images = std::max(worst_cond_images, pc[0].images_max);
  }
  return {{"closed_loop_worst_condition_error_dof_mean", worst_cond_err},
          {"closed_loop_worst_run_error_dof", cl.error_dof_max},
          {"closed_loop_images_max", worst_cond_images},
          {"closed_loop_within_quarter_dof_in_15_images", worst_cond_err <= 0.25 && worst_cond_images <= 15},
          {"closed_loop_every_run_within_quarter_dof", cl.error_dof_max <= 0.25},
          {"closed_loop_more_accurate_than_search",
           cl.error_um < overall[is].error_um && cl.error_um < overall[isu].error_um},
          {"closed_loop_fewer_images_than_search", cl.images < overall[is].images},
          {"closed_loop_ahead_of_search",
           cl.error_um < overall[is].error_um && cl.error_um < overall[isu].error_um &&
               cl.images < overall[is].images}};
}

void PrintText(const nlohmann::json& out) {
  std::printf("%-22s %6s %8s %10s %9s %8s %6s\n", "method", "images", "time_s", "err_um", "err_DoF", "success",
              "conf");
  for (const auto& j : out["methods"])
    std::printf("%-22s %6.1f %8.2f %10.2f %9.3f %8.2f %6.2f\n", j["name"].get<std::string>().c_str(),
                j["images_mean"].get<double>(), j["time_s_mean"].get<double>(), j["error_um_mean"].get<double>(),
                j["error_dof_mean"].get<double>(), j["success_rate"].get<double>(),
                j["confidence_mean"].get<double>());
  std::printf("per condition (images, error um, worst-run error DoF per method):\n");
  for (const auto& jc : out["conditions"]) {
    std::printf("  %s %5.0fx %.2fus DoF %6.1f um:", jc["sample"].get<std::string>().c_str(),
                jc["magnification"].get<double>(), jc["dwell_us"].get<double>(), jc["dof_um"].get<double>());
    for (const auto& jm : jc["methods"])
      std::printf(" | %s %4.1f img %6.2f um (max %.2f DoF)", jm["name"].get<std::string>().c_str(),
                  jm["images_mean"].get<double>(), jm["error_um_mean"].get<double>(),
                  jm["error_dof_max"].get<double>());
    std::printf("\n");
  }
  for (const auto& jc : out["conditions"])
    std::printf("  learned %s %5.0fx: D %.1f um (true %.1f), aperture %.1f um, hysteresis %.1f um, %d frames\n",
                jc["sample"].get<std::string>().c_str(), jc["magnification"].get<double>(),
                jc["learned_dof_um"].get<double>(), jc["dof_um"].get<double>(),
                jc["learned_aperture_um"].get<double>(), jc["learned_hysteresis_um"].get<double>(),
                jc["learning_frames"].get<int>());
  std::printf("wall %.1f s\n", out["wall_s"].get<double>());
}

// The report: settings, methods, conditions, targets.
nlohmann::json BenchJson(const Config& cfg, bool smoke, double wall_s, const std::vector<Condition>& conditions,
                         const Scopes& scopes, const std::vector<LearnedColumn>& learned,
                         const std::vector<MethodSpec>& methods, const std::vector<Job>& jobs,
                         const std::vector<RunResult>& results) {
  std::vector<Stats> overall(methods.size());
  std::vector<std::vector<Stats>> per(conditions.size(), std::vector<Stats>(methods.size()));
  for (size_t i = 0; i < jobs.size(); ++i) {
    overall[jobs[i].method].Add(results[i], cfg.success_dof);
    per[jobs[i].cond][jobs[i].method].Add(results[i], cfg.success_dof);
  }
  nlohmann::json out;
  out["bench"] = "autofocus";
  out["smoke"] = smoke;
  out["frame_px"] = cfg.width;
  out["starts_per_condition"] = cfg.starts;
  out["lens_hysteresis_um"] = cfg.hysteresis_um;
  out["wd_range_mm"] = 2 * cfg.range_half_mm;
  out["uses_truth"] = nlohmann::json::array();  // D and hysteresis learned; W* scores only
  out["optics_source"] = "learned per condition: WD sweep up (coarse, fine) and down (fine), blur matching";
  out["success_criterion"] = "outcome converged and |W_e - W*| <= 0.25 DoF";
  out["time_note"] = "simulated acquisition (dwell x pixels + flyback) + measured core compute; rendering excluded";
  out["wall_s"] = wall_s;
  out["threads"] = cfg.threads;
  for (size_t m = 0; m < methods.size(); ++m) out["methods"].push_back(overall[m].Json(methods[m].name));
  for (size_t c = 0; c < conditions.size(); ++c)
    out["conditions"].push_back(
        ConditionJson(conditions[c], *scopes.at(conditions[c].scenario), learned[c], methods, per[c], cfg));
  out["targets"] = TargetsJson(methods, overall, per);
  return out;
}

int RunBench(int argc, char** argv) {
  Config cfg;
  bool json = false, smoke = false;
  if (const int rc = ParseBenchArgs(argc, argv, &cfg, &json, &smoke); rc >= 0) return rc;
  const std::vector<Condition> conditions = MakeConditions(smoke, &cfg);
  // "compensated" methods use the learned hysteresis; search-uncompensated none.
  std::vector<MethodSpec> methods = {{"closed-loop", Method::kClosedLoop, true},
                                     {"search", Method::kSearch, true},
                                     {"search-uncompensated", Method::kSearch, false},
                                     {"brent", Method::kBrent, true},
                                     {"model", Method::kModel, true}};
  for (const std::string& name : cfg.methods)
    if (std::none_of(methods.begin(), methods.end(), [&](const MethodSpec& m) { return m.name == name; })) {
      std::cerr << "bench autofocus: unknown method '" << name << "'\n";
      return 2;
    }
  if (!cfg.methods.empty())
    std::erase_if(methods, [&](const MethodSpec& m) {
      return std::find(cfg.methods.begin(), cfg.methods.end(), m.name) == cfg.methods.end();
    });
  if (conditions.empty()) {
    std::cerr << "bench autofocus: no condition at the given magnifications\n";
    return 2;
  }
  Scopes scopes;
  try {
    scopes = LoadScopes(conditions, cfg);
  } catch (const std::exception& e) {
    std::cerr << "bench autofocus: " << e.what() << "\n";
    return 2;
  }
  std::vector<Job> jobs;
  for (size_t c = 0; c < conditions.size(); ++c)
    for (size_t m = 0; m < methods.size(); ++m)
      for (int s = 0; s < cfg.starts; ++s) jobs.push_back({c, m, s});
  nlohmann::json out;
  try {
    // The column's optics, learned per condition from its own sweeps.
    std::vector<LearnedColumn> learned(conditions.size());
    for (size_t c = 0; c < conditions.size(); ++c)
      learned[c] = LearnColumn(*scopes.at(conditions[c].scenario), conditions[c], cfg);
    const auto wall0 = std::chrono::steady_clock::now();
    const std::vector<RunResult> results = RunJobs(jobs, scopes, conditions, methods, learned, cfg);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    out = BenchJson(cfg, smoke, wall_s, conditions, scopes, learned, methods, jobs, results);
  } catch (const std::exception& e) {
    std::cerr << "bench autofocus: " << e.what() << "\n";
    return 1;
  }
  if (json)
    std::cout << out.dump(2) << "\n";
  else
    PrintText(out);
  return 0;
}

SEMVS_CLI_COMMAND("bench autofocus", "autofocus methods side by side on the simulator (--json, --smoke)",
                  RunBench);

}  // namespace
}  // namespace semvs::autofocus
