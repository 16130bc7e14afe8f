// `semvs hand-eye`: camera-to-stage rotation and pixel size from stage moves
// on a simulator scenario (rendered in-process), with the error against the
// simulator's truth; optionally the servo with the nominal vs the calibrated
// transform.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

#include "run_hand_eye.h"
#include "semvs/cli/command.h"
#include "semvs/common/check.h"

namespace semvs::calibration {
namespace {

void PrintHuman(const nlohmann::json& j) {
  const auto& h = j["hand_eye"];
  const auto& e = h["error_vs_nominal"];
  const auto& t = j["truth"]["error_vs_nominal"];
  std::printf("%s: %d moves used, rms %.3f px\n", j["scenario"].get<std::string>().c_str(), h["moves_used"].get<int>(),
              h["rms_px"].get<double>());
  std::printf("rotation vs nominal  rx %+.3f ry %+.3f rz %+.3f deg (sigma %.4f %.4f %.4f)  truth %+.3f %+.3f %+.3f\n",
              e["rx_deg"].get<double>(), e["ry_deg"].get<double>(), e["rz_deg"].get<double>(),
              h["rotation_sigma_deg"][0].get<double>(), h["rotation_sigma_deg"][1].get<double>(),
              h["rotation_sigma_deg"][2].get<double>(), t["rx_deg"].get<double>(), t["ry_deg"].get<double>(),
              t["rz_deg"].get<double>());
  std::printf("pixel size  %.5f %.5f px/um (nominal %.5f, truth %.5f)\n", h["px_per_um"][0].get<double>(),
              h["px_per_um"][1].get<double>(), j["nominal_px_per_um"].get<double>(),
              j["truth"]["px_per_um"].get<double>());
  std::printf("handeye_rotation_error_deg %.4f  handeye_scale_error %.5f\n",
              j["handeye_rotation_error_deg"].get<double>(), j["handeye_scale_error"].get<double>());
  if (j.contains("servo"))
    for (const char* k : {"nominal", "calibrated"}) {
      const auto& s = j["servo"][k];
      if (s.contains("error")) {
        std::printf("servo with the %s camera_T_stage: %s\n", k, s["error"].get<std::string>().c_str());
        continue;
      }
      std::printf("servo with the %s camera_T_stage: converged %d success %d in %d iterations, x %+.3f y %+.3f um "
                  "rz %+.4f deg\n",
                  k, s["converged"].get<bool>(), s["success"].get<bool>(), s["iterations"].get<int>(),
                  s["final_error"]["x_um"].get<double>(), s["final_error"]["y_um"].get<double>(),
                  s["final_error"]["rz_deg"].get<double>());
    }
}

int RunHandEye(int argc, char** argv) {
  CLI::App app{"Hand-eye calibration of the camera-to-stage rotation and pixel size from stage moves (x, y, z) "
               "and the image shifts they produce, on a simulator scenario; the truth is read only to report "
               "the error."};
  std::string scenario;
  HandEyeCaptureOptions cap;
  bool json = false, servo = false;
  ServoCase servo_case;
  std::string height_map = "none";
  app.add_option("--scenario", scenario, "simulator scenario (deploy/scenarios), e.g. handeye-sem-1000x")->required();
  app.add_option("--xy-move-px", cap.xy_move_px, "in-plane move length (nominal px)")->check(CLI::PositiveNumber);
  app.add_option("--z-move-px", cap.z_move_px, "z move length (nominal pixel sizes)")->check(CLI::PositiveNumber);
  app.add_option("--seed", cap.seed, "noise seed");
  app.add_flag("--noise-free", cap.noise_free, "render without noise");
  servo_case.max_iterations = 400;
  app.add_flag("--servo", servo, "also run the 5-DoF servo with the nominal and with the calibrated transform");
  app.add_option("--max-iterations", servo_case.max_iterations, "servo iteration limit")->check(CLI::Range(1, 100000));
  app.add_option("--height-map", height_map,
                 "servo: none (lab-honest, start without the scenario's tilt) | truth (diagnostic: the simulator's "
                 "depth map and the full start; listed in uses_truth)")
      ->check(CLI::IsMember({"none", "truth"}));
  app.add_flag("--json", json, "print one JSON object");
  CLI11_PARSE(app, argc, argv);

  const sim::Microscope microscope(sim::LoadScenario(scenario));
  auto run = RunScenarioHandEye(microscope, cap, HandEyeOptions{});
  if (!run.ok()) {
    std::fprintf(stderr, "semvs hand-eye: %s\n", run.status().ToString().c_str());
    return 1;
  }
  nlohmann::json j = run->json;
  if (servo) {
    servo_case.true_height_map = height_map == "truth";
    servo_case.tilt_free_start = !servo_case.true_height_map;
    j["servo"]["nominal"] = ServoWithCameraTStage(microscope, run->nominal_camera_T_stage, servo_case);
    j["servo"]["calibrated"] = ServoWithCameraTStage(microscope, run->calibrated_camera_T_stage, servo_case);
    if (servo_case.true_height_map) j["uses_truth"] = {"height_map (servo only)"};
  }
  if (json) {
    std::cout << j.dump(2) << "\n";
  } else {
    PrintHuman(j);
  }
  return 0;
}

SEMVS_CLI_COMMAND("hand-eye", "camera-to-stage rotation and pixel size from stage moves (simulator scenario)",
                  RunHandEye);

}  // namespace
}  // namespace semvs::calibration
