// `semvs servo-sim`: the photometric servo in a closed loop with the embedded
// simulator, in-process (no DDS).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>

#include "semvs/cli/command.h"
#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"
#include "semvs/servo/closed_loop.h"

namespace semvs::servo {
namespace {

nlohmann::json PoseErrorJson(const Pose6& e) {
  return {{"x_um", e.x_um},           {"y_um", e.y_um},           {"z_um", e.z_um},
          {"rx_deg", e.rx_rad * kRadToDeg}, {"ry_deg", e.ry_rad * kRadToDeg}, {"rz_deg", e.rz_rad * kRadToDeg}};
}

// The command line of `semvs servo-sim`.
struct ServoSimArgs {
  std::string scenario_name, law = "lm", jacobian = "desired", start_text, coarse = "off", noise = "on", depth = "on";
  int dof = 5, max_iterations = 150;
  double gain = 0.5, mu = 1e-3;
  uint64_t seed = 0;
  bool json = false, flat = false, quiet = false;
};

void AddServoSimOptions(CLI::App& app, ServoSimArgs* a) {
  app.add_option("--scenario", a->scenario_name, "scenario name (deploy/scenarios) or .yaml path")->required();
  app.add_option("--dof", a->dof, "5: parallel model, z held at focus; 6: all DoFs")->check(CLI::IsMember({5, 6}));
  app.add_option("--law", a->law, "control law: lm (eq. 5.10) or gn")->check(CLI::IsMember({"lm", "gn"}));
  app.add_option("--jacobian", a->jacobian, "interaction matrix at: desired | current | mean")
      ->check(CLI::IsMember({"desired", "current", "mean"}));
  app.add_option("--start", a->start_text,
                 "start as offset from the goal: x_um,y_um,z_um,rx_deg,ry_deg,rz_deg (default: the scenario's)");
  app.add_option("--coarse", a->coarse, "coarse global alignment first: on | off")->check(CLI::IsMember({"on", "off"}));
  app.add_option("--noise", a->noise, "noisy renders: on | off")->check(CLI::IsMember({"on", "off"}));
  app.add_option("--depth", a->depth, "give the servo the desired depth map: on | off")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--gain", a->gain, "lambda (1/s)")->check(CLI::PositiveNumber);
  app.add_option("--mu", a->mu, "LM coefficient mu")->check(CLI::NonNegativeNumber);
  app.add_option("--max-iterations", a->max_iterations, "iteration limit")->check(CLI::Range(1, 100000));
  app.add_option("--seed", a->seed, "noise seed (0: the scenario's)");
  app.add_flag("--flat", a->flat, "replace the sample by a planar membrane (no relief): tilt unobservable");
  app.add_flag("--quiet", a->quiet, "no per-iteration lines");
  app.add_flag("--json", a->json, "print one JSON object");
}

// The scenario, its sample replaced by a planar membrane with --flat.
sim::Scenario SimScenario(const ServoSimArgs& a) {
  sim::Scenario scenario = sim::LoadScenario(a.scenario_name);
  if (a.flat) {
    sim::MembraneOptions m;
    m.relief_um = 0;
    m.wrinkle_height_um = 0;
    scenario.sample = sim::MakeMembrane(m);
  }
  return scenario;
}

ServoOptions ServoOptionsOf(const ServoSimArgs& a) {
  ServoOptions servo;
  Parse(a.law, &servo.law);
  Parse(a.jacobian, &servo.jacobian);
  servo.gain = a.gain;
  servo.mu = a.mu;
  servo.coarse.enabled = a.coarse == "on";
  return servo;
}

ClosedLoopOptions LoopOptionsOf(const ServoSimArgs& a) {
  ClosedLoopOptions loop;
  loop.dof = a.dof;
  loop.max_iterations = a.max_iterations;
  loop.noise = a.noise == "on";
  loop.use_depth = a.depth == "on";
  loop.seed = a.seed;
  return loop;
}

nlohmann::json LoopJson(const ServoSimArgs& a, const sim::Scenario& scenario, const ClosedLoopOptions& loop,
                        const ClosedLoopResult& r) {
  nlohmann::json j;
  j["scenario"] = scenario.name;
  j["dof"] = a.dof;
  j["law"] = a.law;
  j["jacobian"] = a.jacobian;
  j["coarse"] = a.coarse == "on";
  j["flat"] = a.flat;
  // Simulator truths handed to the loop: the true depth (--depth on) and the
  // column focused at the goal (LoopColumn).
  j["uses_truth"] = loop.use_depth ? nlohmann::json::array({"height_map", "in_focus_wd"}) : nlohmann::json::array({"in_focus_wd"});
  j["converged"] = r.converged;
  j["success"] = r.success;
  j["iterations"] = r.iterations;
  j["coarse_steps"] = r.coarse_steps;
  j["start_error"] = PoseErrorJson(Pose6::FromVector(r.start.AsVector() - scenario.goal_pose.AsVector()));
  j["final_error"] = PoseErrorJson(r.final_error);
  j["controlled_dofs"] = DofMaskToString(r.dof_mask);
  j["weak_dofs"] = DofMaskToString(r.final_diagnostics.weak_dof_mask);
  j["final_error_mean_abs"] = r.final_diagnostics.error_mean_abs;
  j["condition_number"] = r.final_diagnostics.condition_number;
  j["condition_number_raw"] = r.final_diagnostics.condition_number_raw;
  j["singular_values"] = std::vector<double>(
      r.final_diagnostics.singular_values.begin(),
      r.final_diagnostics.singular_values.begin() + r.final_diagnostics.singular_value_count);
  j["mean_step_ms"] = r.mean_step_ms;
  nlohmann::json log = nlohmann::json::array();
  for (const auto& rec : r.log)
    log.push_back({{"iteration", rec.iteration},
                   {"phase", ToString(rec.phase)},
                   {"error_mean_abs", rec.error_mean_abs},
                   {"pose_error", PoseErrorJson(rec.pose_error)},
                   {"twist", std::vector<double>(rec.twist.data(), rec.twist.data() + 6)}});
  j["log"] = log;
  return j;
}

void PrintLoop(const ServoSimArgs& a, const ClosedLoopResult& r) {
  if (!a.quiet)
    for (const auto& rec : r.log)
      std::printf("%4d %-6s |e|/px %8.3f  err %s\n", rec.iteration, ToString(rec.phase), rec.error_mean_abs,
                  rec.pose_error.ToStringDegrees().c_str());
  std::printf("%s after %d iterations (%d coarse), success %s\nfinal error: %s\nweak DoFs: %s, cond %.3g\n",
              r.converged ? "converged" : "NOT converged", r.iterations, r.coarse_steps, r.success ? "yes" : "no",
              r.final_error.ToStringDegrees().c_str(), DofMaskToString(r.final_diagnostics.weak_dof_mask).c_str(),
              r.final_diagnostics.condition_number);
}

int RunServoSim(int argc, char** argv) {
  CLI::App app{"Photometric visual servoing in a closed loop with the simulator (thesis §5.1, §5.3.3)"};
  ServoSimArgs a;
  AddServoSimOptions(app, &a);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const sim::Scenario scenario = SimScenario(a);
  const sim::Microscope microscope(scenario);
  const Pose6 goal = scenario.goal_pose;
  const Pose6 offset = a.start_text.empty() ? scenario.start_offset : Pose6::ParseCliDegrees(a.start_text);
  const Pose6 start = Pose6::FromVector(goal.AsVector() + offset.AsVector());
  const FeatureOptions feature = FeatureOptionsFor(microscope, goal);
  if (a.dof == 6 && feature.projection == ProjectionModel::kParallel)
    std::fprintf(stderr,
                 "semvs servo-sim: warning: 6 DoF on a parallel-projection scenario: v_z has a null column "
                 "(eq. 3.13) and is not controlled; use --dof 5 or a perspective scenario\n");
  const ClosedLoopOptions loop = LoopOptionsOf(a);
  auto result = RunClosedLoop(microscope, goal, start, feature, ServoOptionsOf(a), loop);
  if (!result.ok()) {
    std::fprintf(stderr, "semvs servo-sim: %s\n", result.status().ToString().c_str());
    return 1;
  }
  if (a.json) {
    std::printf("%s\n", LoopJson(a, scenario, loop, *result).dump(1).c_str());
  } else {
    PrintLoop(a, *result);
  }
  return 0;
}

SEMVS_CLI_COMMAND("servo-sim", "photometric servo in a closed loop with the simulator (no DDS)", RunServoSim);

}  // namespace
}  // namespace semvs::servo
