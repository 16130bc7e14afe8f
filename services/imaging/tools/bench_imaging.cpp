// `semvs bench render`: render time per frame with every effect on, against
// the scan time of the thesis's medium scan speed (3.3 us/pixel).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <iostream>
#include <thread>

#include <opencv2/core/utility.hpp>

#include "semvs/cli/command.h"
#include "semvs/imaging/sim.h"

namespace semvs::sim {
namespace {

int RunBenchRender(int argc, char** argv) {
  CLI::App app{"Benchmark the simulator: ms per frame with all effects on (512x512 and 1024x768)."};
  bool smoke = false, json = false;
  std::string scenario_name = "thesis-sem-1000x";
  int frames = 40;
  int threads = 0;
  app.add_flag("--smoke", smoke, "a run of a few seconds");
  app.add_flag("--json", json, "print JSON");
  app.add_option("--scenario", scenario_name, "scenario");
  app.add_option("--frames", frames, "frames per size")->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "OpenCV worker threads (0: all cores; 1: serial, CPU time = work)")
      ->check(CLI::Range(0, 64));
  CLI11_PARSE(app, argc, argv);
  try {
    if (threads > 0) cv::setNumThreads(threads);
    Scenario sc = LoadScenario(scenario_name);
    // Every effect on.
    PhysicsOptions& ph = sc.physics;
    ph.edge_tilt_contrast = true;
    ph.drift = ph.brightness_wander = ph.brightness_steps = ph.wd_rotation_scale = true;
    ph.line_correlation = std::max(ph.line_correlation, 0.3);
    const Microscope scope(sc);
    // The start pose of the scenario: defocused and tilted (per-pixel blur).
    const Pose6 pose = Pose6::FromVector(sc.goal_pose.AsVector() + sc.start_offset.AsVector());
    if (smoke) frames = std::min(frames, 5);
    nlohmann::json results = nlohmann::json::array();
    for (const auto& [w, h] : std::vector<std::pair<int, int>>{{512, 512}, {1024, 768}}) {
      ColumnState col = sc.column;
      col.width = w;
      col.height = h;
      col.dwell_time_us = 3.3;  // medium scan speed (thesis §5.3.3)
      std::vector<double> ms;
      scope.Render(pose, col, 0, 0);  // warm-up
      const std::clock_t cpu0 = std::clock();  // process CPU time, all threads
      for (int i = 0; i < frames; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        const SimImage img = scope.Render(pose, col, static_cast<uint64_t>(i + 1), 0.5 * i);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      const double cpu_ms = 1e3 * static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC / frames;
      std::vector<double> sorted = ms;
      std::sort(sorted.begin(), sorted.end());
      double mean = 0;
      for (double v : ms) mean += v / ms.size();
      const double scan_ms = col.FrameTimeS() * 1e3;
      results.push_back({{"width", w},
                         {"height", h},
                         {"frames", frames},
                         {"ms_per_frame", mean},
                         {"ms_per_frame_median", sorted[sorted.size() / 2]},
                         {"ms_per_frame_min", sorted.front()},
                         {"cpu_ms_per_frame", cpu_ms},
                         {"scan_time_ms_medium", scan_ms},
                         {"faster_than_scan", scan_ms / mean}});
    }
    nlohmann::json out = {{"bench", "render"},
                          {"scenario", sc.name},
                          {"effects", "defocus(per-pixel), edge/tilt, noise, line correlation, drift, wander, steps, wd rotation/scale"},
                          {"cores", std::thread::hardware_concurrency()},
                          {"opencv_threads", cv::getNumThreads()},
                          {"smoke", smoke},
                          {"results", results}};
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      for (const auto& r : results)
        std::printf("%dx%d: %.2f ms/frame (median %.2f, min %.2f; CPU %.2f ms), scan %.0f ms -> %.0fx faster\n",
                    r["width"].get<int>(), r["height"].get<int>(), r["ms_per_frame"].get<double>(),
                    r["ms_per_frame_median"].get<double>(), r["ms_per_frame_min"].get<double>(),
                    r["cpu_ms_per_frame"].get<double>(),
                    r["scan_time_ms_medium"].get<double>(), r["faster_than_scan"].get<double>());
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "semvs bench render: " << e.what() << "\n";
    return 2;
  }
}

SEMVS_CLI_COMMAND("bench render", "simulator render time per frame (all effects on)", RunBenchRender);

}  // namespace
}  // namespace semvs::sim
