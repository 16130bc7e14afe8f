// `semvs render`: one simulated frame offline, prints its column state.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "semvs/cli/command.h"
#include "semvs/common/check.h"
#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"

namespace semvs::sim {
namespace {

int RunRender(int argc, char** argv) {
  CLI::App app{"Render one simulated SEM frame of a scenario (offline, no DDS)."};
  std::string scenario_name, pose_text, out_path, projection;
  double wd_mm = 0, magnification = 0, dwell_us = 0;
  uint64_t seed = 1;
  bool json = false, noise_free = false, start = false;
  int width = 0, height = 0;
  app.add_option("--scenario", scenario_name, "scenario name (deploy/scenarios) or .yaml path")->required();
  app.add_option("--pose", pose_text, "stage pose x_um,y_um,z_um,rx_deg,ry_deg,rz_deg (default: the goal)");
  app.add_flag("--start", start, "use the scenario's start pose (goal + start_offset)");
  app.add_option("--wd-mm", wd_mm, "working distance (mm)");
  app.add_option("--magnification", magnification, "magnification (x)");
  app.add_option("--dwell-us", dwell_us, "dwell time per pixel (us)");
  app.add_option("--width", width, "frame width (px)");
  app.add_option("--height", height, "frame height (px)");
  app.add_option("--projection", projection, "parallel | perspective")->check(CLI::IsMember({"parallel", "perspective"}));
  app.add_option("--seed", seed, "noise seed");
  app.add_flag("--noise-free", noise_free, "no noise, no time effects");
  app.add_option("--out", out_path, "output PNG")->required();
  app.add_flag("--json", json, "print the column state as JSON");
  CLI11_PARSE(app, argc, argv);
  try {
    const Scenario sc = LoadScenario(scenario_name);
    Pose6 pose = sc.goal_pose;
    SEMVS_THROW_UNLESS(!(start && !pose_text.empty()), "--start and --pose are exclusive");
    if (start) pose = Pose6::FromVector(sc.goal_pose.AsVector() + sc.start_offset.AsVector());
    if (!pose_text.empty()) pose = Pose6::ParseCliDegrees(pose_text);
    ColumnState col = sc.column;
    if (wd_mm != 0) col.working_distance_mm = wd_mm;
    if (magnification != 0) col.magnification = magnification;
    if (dwell_us != 0) col.dwell_time_us = dwell_us;
    if (width != 0) col.width = width;
    if (height != 0) col.height = height;
    if (!projection.empty()) col.projection = projection == "parallel" ? Projection::kParallel : Projection::kPerspective;
    std::string why;
    SEMVS_THROW_UNLESS(col.IsValid(&why), why);
    const Microscope scope(sc);
    const auto t0 = std::chrono::steady_clock::now();
    const SimImage img = noise_free ? scope.RenderNoiseFree(pose, col) : scope.Render(pose, col, seed);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    SEMVS_THROW_UNLESS(cv::imwrite(out_path, img.frame.image), "cannot write '" << out_path << "'");
    double zmin = 0, zmax = 0, smin = 0, smax = 0;
    nlohmann::json in_focus = nullptr;  // none when the optical axis misses the sample
    try {
      in_focus = scope.InFocusWorkingDistanceMm(pose);
    } catch (const InputError&) {
    }
    cv::minMaxLoc(img.depth_um, &zmin, &zmax);
    cv::minMaxLoc(img.sigma_px, &smin, &smax);
    nlohmann::json j = {
        {"scenario", sc.name},
        {"out", out_path},
        {"stage_pose", pose.ToStringDegrees()},
        {"magnification", col.magnification},
        {"working_distance_mm", col.working_distance_mm},
        {"dwell_time_us", col.dwell_time_us},
        {"probe_current_pa", col.probe_current_pa},
        {"frame_averaging", col.frame_averaging},
        {"width", col.width},
        {"height", col.height},
        {"projection", col.projection == Projection::kParallel ? "parallel" : "perspective"},
        {"pixel_size_um", img.frame.pixel_size_um},
        {"frame_time_s", col.FrameTimeS()},
        {"depth_of_field_um", scope.DepthOfFieldUm(col)},
        {"in_focus_wd_mm", in_focus},
        {"depth_um", {zmin, zmax}},
        {"sigma_px", {smin, smax}},
        {"seed", seed},
        {"render_ms", ms},
    };
    if (json) {
      std::cout << j.dump(2) << "\n";
    } else {
      std::printf("%s: %dx%d  M=%.0fx  WD=%.4f mm  dwell=%.2f us  pixel=%.4f um  DoF=%.1f um  sigma=%.2f..%.2f px  (%.1f ms) -> %s\n",
                  sc.name.c_str(), col.width, col.height, col.magnification, col.working_distance_mm,
                  col.dwell_time_us, img.frame.pixel_size_um, scope.DepthOfFieldUm(col), smin, smax, ms,
                  out_path.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "semvs render: " << e.what() << "\n";
    return 2;
  }
}

SEMVS_CLI_COMMAND("render", "render one simulated frame of a scenario to PNG", RunRender);

}  // namespace
}  // namespace semvs::sim
