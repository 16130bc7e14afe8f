// `semvs position-sim` and `semvs bench position`: the hybrid loop in-process.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <random>

#include "semvs/cli/command.h"
#include "sim/sim_position.h"

namespace semvs::supervisor {
namespace {

nlohmann::json PoseJson(const Pose6& p) {
  return {{"x_um", p.x_um},
          {"y_um", p.y_um},
          {"z_um", p.z_um},
          {"rx_deg", p.rx_rad * kRadToDeg},
          {"ry_deg", p.ry_rad * kRadToDeg},
          {"rz_deg", p.rz_rad * kRadToDeg}};
}

int RunPositionSim(int argc, char** argv) {
  CLI::App app{"hybrid 6-DoF positioning against the simulator, in-process (no DDS)", "semvs position-sim"};
  SimPositionOptions o;
  std::string start;
  bool json = false;
  app.add_option("--scenario", o.scenario, "scenario name")->capture_default_str();
  app.add_option("--start", start, "start offset from the goal: x_um,y_um,z_um,rx_deg,ry_deg,rz_deg");
  app.add_flag("--coarse", o.coarse, "coarse alignment before the fine servo");
  app.add_option("--seed", o.seed, "noise seed")->capture_default_str();
  app.add_option("--max-iterations", o.hybrid.max_iterations)->capture_default_str();
  app.add_flag("--json", json, "JSON output");
  CLI11_PARSE(app, argc, argv);
  if (!start.empty()) {
    o.override_start = true;
    o.start_offset = Pose6::ParseCliDegrees(start);
  }
  auto r = RunSimPosition(o);
  if (!r.ok()) {
    std::fprintf(stderr, "semvs position-sim: %s\n", r.status().ToString().c_str());
    return 1;
  }
  if (json) {
    nlohmann::json j{{"converged", r->converged}, {"stage", r->final_stage}, {"iterations", r->iterations},
                     {"final_error", PoseJson(r->final_error)}, {"compute_ms_per_iteration", r->compute_ms_mean}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    for (const auto& h : r->history)
      std::printf("%3d %-30s e/px %6.2f G %8.1f/%8.1f  err %s\n", h.iteration, h.stage.c_str(), h.error_mean_abs, h.g,
                  h.g_desired, h.error.ToStringDegrees().c_str());
    std::printf("%s after %d iterations; final error %s; compute %.2f ms/iteration\n", r->final_stage.c_str(),
                r->iterations, r->final_error.ToStringDegrees().c_str(), r->compute_ms_mean);
  }
  return r->converged ? 0 : 1;
}

SEMVS_CLI_COMMAND("position-sim", "hybrid 6-DoF positioning against the simulator, in-process", RunPositionSim);

}  // namespace
}  // namespace semvs::supervisor
