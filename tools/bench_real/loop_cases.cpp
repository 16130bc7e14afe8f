// loops[]: the closed loops on the real-texture samples (deploy/scenarios/
// real-*.yaml, albedo from images Debian ships), judged on the simulator's
// truth against the limits used for the synthetic scenarios: x, y 0.1 µm,
// z 2 µm, θz 0.005° (thesis §5.3.3 at 1000x); autofocus within 0.25 depth of
// field (the autofocus bench's success criterion).
#include <chrono>
#include <cmath>
#include <random>

#include "pose_json.h"
#include "real_bench.h"
#include "semvs/autofocus/autofocus.h"
#include "semvs/imaging/sim.h"
#include "semvs/servo/closed_loop.h"
#include "sim/sim_position.h"

namespace semvs::bench_real {
namespace {

constexpr double kXyLimitUm = 0.1, kZLimitUm = 2.0, kRzLimitDeg = 0.005;

bool WithinLimits(const Pose6& e, bool check_z) {
  return std::abs(e.x_um) < kXyLimitUm && std::abs(e.y_um) < kXyLimitUm &&
         std::abs(e.rz_rad) < kRzLimitDeg * kDegToRad && (!check_z || std::abs(e.z_um) < kZLimitUm);
}

nlohmann::json ServoCase(const std::string& scenario, int max_iterations) {
  const sim::Scenario sc = sim::LoadScenario(scenario);
  const sim::Microscope mic(sc);
  const Pose6 goal = sc.goal_pose;
  // In-plane start of the scenario (x, y, θz); z at focus, no tilt (5 DoF, parallel).
  const Pose6 start{goal.x_um + sc.start_offset.x_um, goal.y_um + sc.start_offset.y_um, goal.z_um, goal.rx_rad,
                    goal.ry_rad, goal.rz_rad + sc.start_offset.rz_rad};
  const servo::FeatureOptions feature = servo::FeatureOptionsFor(mic, goal);
  servo::ServoOptions o;
  o.gain = 0.6;
  o.coarse.enabled = true;
  servo::ClosedLoopOptions loop;
  loop.max_iterations = max_iterations;
  loop.record = false;
  auto r = servo::RunClosedLoop(mic, goal, start, feature, o, loop);
  nlohmann::json j{{"loop", "servo 5-DoF (photometric, coarse alignment, in-process)"}, {"scenario", scenario}};
  if (!r.ok()) {
    j["converged"] = false;
    j["error"] = r.status().ToString();
    return j;
  }
  j["converged"] = r->converged;
  j["iterations"] = r->iterations;
  j["start_error"] = supervisor::PoseJson(Pose6::FromVector(start.AsVector() - goal.AsVector()));
  j["final_error"] = supervisor::PoseJson(r->final_error);
  j["within_limits"] = r->converged && WithinLimits(r->final_error, false);
  j["step_ms"] = r->mean_step_ms;
  return j;
}

nlohmann::json HybridCase(const std::string& scenario, bool use_depth, int max_iterations) {
  supervisor::SimPositionOptions o;
  o.scenario = scenario;
  o.use_depth = use_depth;
  o.coarse = true;
  o.hybrid.max_iterations = max_iterations;
  auto r = supervisor::RunSimPosition(o);
  nlohmann::json j{{"loop", "hybrid 6-DoF positioning (the demo's law, in-process step mode)"},
                   {"scenario", scenario},
                   {"height_map", use_depth}};
  if (!r.ok()) {
    j["converged"] = false;
    j["error"] = r.status().ToString();
    return j;
  }
  j["converged"] = r->converged;
  j["outcome"] = r->final_stage;
  j["iterations"] = r->iterations;
  j["start_error"] = supervisor::PoseJson(r->start_error);
  j["final_error"] = supervisor::PoseJson(r->final_error);
  j["within_limits"] = r->converged && WithinLimits(r->final_error, true);
  j["compute_ms_per_iteration"] = r->compute_ms_mean;
  return j;
}

// Autofocus from a start WD `offset_mm` off the in-focus WD, on the scenario's
// column (no lens hysteresis); the success is |W − W*| ≤ 0.25 D.
nlohmann::json AutofocusCase(const std::string& scenario, const std::vector<double>& offsets_mm) {
  const sim::Scenario sc = sim::LoadScenario(scenario);
  const sim::Microscope mic(sc);
  const Pose6 pose = sc.goal_pose;
  const double w_true = mic.InFocusWorkingDistanceMm(pose);
  sim::ColumnState column = sc.column;
  const double dof_um = mic.DepthOfFieldUm(column);
  autofocus::Options o;
  o.wd_min_mm = w_true - 1.0;
  o.wd_max_mm = w_true + 1.0;
  o.depth_of_field_um = dof_um;
  auto af = autofocus::Autofocus::Create(o);
  nlohmann::json j{{"loop", "autofocus (closed-loop method, in-process)"}, {"scenario", scenario},
                   {"depth_of_field_um", dof_um}};
  if (!af.ok()) {
    j["converged"] = false;
    j["error"] = af.status().ToString();
    return j;
  }
  nlohmann::json runs = nlohmann::json::array();
  bool all = true;
  uint64_t seed = 1;
  for (double offset : offsets_mm) {
    column.working_distance_mm = w_true + offset;  // where the column starts
    autofocus::StepOutput out = af->Start(column.working_distance_mm);
    int frames = 0;
    while (out.command.kind == autofocus::Command::kAcquire && frames < 200) {
      if (!out.command.wd_mm.empty()) column.working_distance_mm = out.command.wd_mm.back();
      const sim::SimImage img = mic.Render(pose, column, seed++);
      out = af->Step(img.frame, out.state);
      ++frames;
    }
    if (!out.command.wd_mm.empty()) column.working_distance_mm = out.command.wd_mm.back();
    const double err_um = std::abs(column.working_distance_mm - w_true) * 1e3;
    const bool ok = out.state.outcome == autofocus::Outcome::kConverged && err_um <= 0.25 * dof_um;
    all = all && ok;
    runs.push_back({{"start_offset_mm", offset},
                    {"outcome", std::string(autofocus::ToString(out.state.outcome))},
                    {"images", out.state.images},
                    {"final_error_um", err_um},
                    {"final_error_dof", err_um / dof_um},
                    {"confidence", out.state.confidence},
                    {"message", out.state.message}});
  }
  j["runs"] = runs;
  j["converged"] = all;
  j["within_limits"] = all;
  return j;
}

}  // namespace

nlohmann::json RunLoopCases(const RealOptions& options) {
  nlohmann::json out = nlohmann::json::array();
  if (options.smoke) {
    out.push_back(ServoCase("real-baboon-1000x", 40));
    out.push_back(HybridCase("real-klimt-relief-1000x", true, 15));
    out.push_back(AutofocusCase("real-baboon-1000x", {0.3}));
    return out;
  }
  for (const char* s : {"real-baboon-1000x", "real-klimt-1000x"}) out.push_back(ServoCase(s, 150));
  out.push_back(HybridCase("real-klimt-relief-1000x", true, 250));
  out.push_back(HybridCase("real-klimt-1000x", false, 250));
  out.push_back(HybridCase("real-baboon-1000x", false, 250));
  for (const char* s : {"real-baboon-1000x", "real-klimt-1000x"}) out.push_back(AutofocusCase(s, {-0.6, -0.2, 0.3, 0.7}));
  return out;
}

}  // namespace semvs::bench_real
