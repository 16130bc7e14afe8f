// `semvs bench servo`: per-iteration cost of the photometric servo (feature +
// interaction matrix + law) at the scenario's frame size on one core, ViSP
// 3.5 side by side (separate peer process, see visp_peer.cpp), and the success
// rate over seeded random far starts with and without the coarse alignment.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "semvs/cli/command.h"
#include "semvs/imaging/sim.h"
#include "semvs/servo/closed_loop.h"
#include "semvs/servo/fd_check.h"
#include "semvs/imaging/samples.h"

namespace semvs::servo {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Median ms of ServoStep over `n` iterations cycling through `frames`.
double TimeSteps(const std::vector<Frame>& frames, const DesiredImage& desired, const ServoOptions& o, int n) {
  ServoWorkspace ws;
  ServoState state;
  (void)ServoStep(frames[0], desired, o, state, &ws);  // warm the workspace
  std::vector<double> ms;
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const ServoOutput out = ServoStep(frames[size_t(i) % frames.size()], desired, o, state, &ws);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    SEMVS_DEMAND(out.status.ok(), out.status.ToString());
  }
  return Median(ms);
}

nlohmann::json RunVispPeer(const std::vector<Frame>& frames, const Frame& desired, double focal_px, double depth_m,
                           int iterations) {
  const std::string peer = cli::BinaryDir() + "/semvs-servo-visp-peer";
  if (!std::filesystem::exists(peer)) return {{"available", false}, {"reason", "semvs-servo-visp-peer not built (no ViSP)"}};
  const auto dir = std::filesystem::temp_directory_path() / ("semvs-bench-servo-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::string cmd = peer;
  const auto put = [&](const Frame& f, const std::string& name) {
    const std::string p = (dir / name).string();
    cv::imwrite(p, f.image);
    cmd += " " + p;
  };
  put(desired, "desired.pgm");
  for (size_t i = 0; i < frames.size(); ++i) put(frames[i], "current" + std::to_string(i) + ".pgm");
  char buf[64];
  std::snprintf(buf, sizeof buf, " --focal-px %.6f --depth-m %.9f --iterations %d", focal_px, depth_m, iterations);
  cmd += buf;
  std::string out;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char line[512];
    while (std::fgets(line, sizeof line, p)) out += line;
    const int rc = ::pclose(p);
    std::filesystem::remove_all(dir);
    if (rc != 0) return {{"available", false}, {"reason", "peer exited with " + std::to_string(rc)}};
  }
  try {
    nlohmann::json j = nlohmann::json::parse(out);
    j["available"] = true;
    return j;
  } catch (const std::exception& e) {
    return {{"available", false}, {"reason", std::string("peer output: ") + e.what()}};
  }
}

// Issue 16: 1 − ||fd − L|| / ||fd|| per DoF of the interaction matrix against
// central differences of the simulator (fd_check.h: noise-free renders, an
// area-integrating pixel, 256 px). Parallel: the relief membrane at 1000x
// with its depth map (v_z has no column, eq. 3.13); perspective: the 60x
// optical column on a planar and on a relief membrane and on the scenario's
// MEMS part (vertical walls: outside the rigid-surface model, measured).
nlohmann::json JacobianFdAgreement(bool smoke) {
  static const char* kNames[6] = {"x", "y", "z", "rx", "ry", "rz"};
  auto run = [&](sim::Scenario sc, const std::vector<int>& dofs) {
    sc.physics.edge_tilt_contrast = false;  // luminance constancy, eq. 5.5
    FdCheckOptions o;
    if (smoke) o.supersample = 2;
    nlohmann::json j;
    auto cols = CheckInteractionMatrix(sc, dofs, o);
    if (!cols.ok()) return nlohmann::json{{"error", cols.status().ToString()}};
    double worst = 1;
    for (const FdColumn& c : *cols) {
      j[kNames[c.dof]] = c.agreement;
      worst = std::min(worst, c.agreement);
    }
    j["min"] = worst;
    return j;
  };
  auto membrane = [](const std::string& scenario, double size_um, double texel_um, bool relief) {
    sim::Scenario sc = sim::LoadScenario(scenario);
    sim::MembraneOptions m;
    m.size_um = size_um;
    m.texel_um = texel_um;
    if (!relief) m.relief_um = m.wrinkle_height_um = 0;
    sc.sample = sim::MakeMembrane(m);
    return sc;
  };
  nlohmann::json out;
  out["parallel"] = run(membrane("thesis-sem-1000x", 600, 0.25, true), {0, 1, 3, 4, 5});
  out["perspective"] = run(membrane("thesis-optical-60x", 2400, 1.0, false), {0, 1, 2, 3, 4, 5});
  if (!smoke) {
    out["perspective_relief"] = run(membrane("thesis-optical-60x", 2400, 1.0, true), {0, 1, 2, 3, 4, 5});
    out["perspective_mems"] = run(sim::LoadScenario("thesis-optical-60x"), {0, 1, 2, 3, 4, 5});
  }
  out["method"] = "1 - |fd - L|/|fd| per column, central differences of noise-free renders at 256 px, each "
                  "rendered at 4x (smoke 2x) over the same field, Gaussian 0.8 px and area-averaged (fd_check.h); "
                  "SE tilt yield off; parallel: relief membrane 1000x with depth map; perspective: planar membrane "
                  "60x; perspective_relief: relief membrane 60x; perspective_mems: thesis-optical-60x's MEMS";
  return out;
}

int RunBenchServo(int argc, char** argv) {
  CLI::App app{"Photometric servo benchmark: iteration cost (ours vs ViSP 3.5) and success rate over far starts"};
  bool smoke = false, json = false;
  std::string scenario_name = "thesis-sem-1000x";
  int starts = 50, max_iterations = 60, timing_iterations = 200;
  app.add_flag("--smoke", smoke, "a run of a few seconds (256 px, 3 starts)");
  app.add_flag("--json", json, "print one JSON object");
  app.add_option("--scenario", scenario_name, "scenario (parallel projection)");
  app.add_option("--starts", starts, "random starts for the success rate")->check(CLI::Range(1, 1000));
  app.add_option("--max-iterations", max_iterations, "iteration limit per start")->check(CLI::Range(1, 10000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  cv::setNumThreads(1);  // one core: the figure the issue asks for
  sim::Scenario sc = sim::LoadScenario(scenario_name);
  if (smoke) {
    sc.column.width = 256;
    sc.column.height = 256;
    starts = std::min(starts, 3);
    max_iterations = std::min(max_iterations, 30);
    timing_iterations = 30;
  }
  const sim::Microscope mic(sc);
  const Pose6 goal = sc.goal_pose;
  const sim::ColumnState column = LoopColumn(mic, goal);
  const FeatureOptions feature = FeatureOptionsFor(mic, goal);
  const sim::SimImage desired_img = mic.Render(goal, column, sc.seed);
  auto desired = DesiredImage::Make(desired_img.frame, feature, desired_img.depth_um);
  if (!desired.ok()) {
    std::fprintf(stderr, "semvs bench servo: %s\n", desired.status().ToString().c_str());
    return 1;
  }
  // Current frames near the goal (the fine servo's working regime).
  std::vector<Frame> frames;
  for (int i = 0; i < 8; ++i) {
    const Pose6 q{goal.x_um + 0.3 * (i - 4), goal.y_um - 0.2 * i, goal.z_um, 0, 0, goal.rz_rad + 0.001 * (i - 4)};
    frames.push_back(mic.Render(q, column, sc.seed + 100 + uint64_t(i)).frame);
  }
  const auto time_cfg = [&](const FeatureOptions& f, JacobianAt at, uint8_t mask) {
    auto d = DesiredImage::Make(desired_img.frame, f, desired_img.depth_um);
    SEMVS_DEMAND(d.ok(), d.status().ToString());
    ServoOptions o;
    o.jacobian = at;
    o.dof_mask = mask;
    return TimeSteps(frames, *d, o, timing_iterations);
  };
  const double ms_par = time_cfg(feature, JacobianAt::kDesired, kDof5);
  const double ms_par_cur = time_cfg(feature, JacobianAt::kCurrent, kDof5);
  const double ms_par_mean = time_cfg(feature, JacobianAt::kMean, kDof5);
  FeatureOptions persp = feature;
  persp.projection = ProjectionModel::kPerspective;
  persp.focal_px = mic.PixelsPerUm(column) * sc.physics.nominal_wd_mm * 1000.0;
  const double ms_persp = time_cfg(persp, JacobianAt::kDesired, kDof6);
  const double depth_m = (feature.camera_T_stage * feature.reference_point_stage_um).z() * 1e-6;
  const nlohmann::json visp = RunVispPeer(frames, desired_img.frame, persp.focal_px, depth_m, smoke ? 5 : 30);

  // Success rate: x-y uniform within +-30 % of the field of view, theta_z
  // within +-10 deg; 5 DoF, LM at the desired pose, noisy renders.
  const double fov_um = column.width / mic.PixelsPerUm(column);
  std::mt19937_64 rng(20260101);
  std::uniform_real_distribution<double> uxy(-0.3 * fov_um, 0.3 * fov_um), urz(-10 * kDegToRad, 10 * kDegToRad);
  int ok_coarse = 0, ok_plain = 0;
  std::vector<double> its_coarse, its_plain;
  const auto t_start = std::chrono::steady_clock::now();
  for (int s = 0; s < starts; ++s) {
    const Pose6 offset{uxy(rng), uxy(rng), 0, 0, 0, urz(rng)};
    const Pose6 start = Pose6::FromVector(goal.AsVector() + offset.AsVector());
    for (bool coarse : {true, false}) {
      ServoOptions o;
      o.gain = 0.6;
      o.coarse.enabled = coarse;
      ClosedLoopOptions loop;
      loop.max_iterations = max_iterations;
      loop.record = false;
      loop.seed = sc.seed + 7919 * uint64_t(s + 1);
      auto r = RunClosedLoop(mic, goal, start, feature, o, loop);
      const bool ok = r.ok() && r->success;
      (coarse ? ok_coarse : ok_plain) += ok;
      if (r.ok()) (coarse ? its_coarse : its_plain).push_back(r->iterations);
    }
  }
  const double loop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  nlohmann::json j;
  j["jacobian_fd_agreement"] = JacobianFdAgreement(smoke);
  j["bench"] = "servo";
  // Simulator truths handed to the servo here: the desired view's true depth
  // (DesiredImage, RunClosedLoop's use_depth) and the column focused at the goal.
  j["uses_truth"] = nlohmann::json::array({"height_map", "in_focus_wd"});
  j["smoke"] = smoke;
  j["scenario"] = sc.name;
  j["image_size"] = {column.width, column.height};
  j["threads"] = 1;
  j["iteration_ms"] = ms_par;
  j["iteration_ms_by_config"] = {{"parallel5_lm_desired", ms_par},
                                 {"parallel5_lm_current", ms_par_cur},
                                 {"parallel5_lm_mean", ms_par_mean},
                                 {"perspective6_lm_desired", ms_persp}};
  j["visp"] = visp;
  if (visp.value("available", false)) {
    j["visp_iteration_ms"] = visp["visp_servo_ms"];
    j["visp_lm_iteration_ms"] = visp["visp_lm_ms"];
  } else {
    j["visp_iteration_ms"] = nullptr;
  }
  j["success_rate"] = {{"coarse", double(ok_coarse) / starts}, {"plain", double(ok_plain) / starts}};
  j["starts"] = starts;
  j["max_iterations"] = max_iterations;
  j["median_iterations"] = {{"coarse", Median(its_coarse)}, {"plain", Median(its_plain)}};
  j["success_rate_wall_s"] = loop_s;
  j["method"] =
      "ServoStep median over " + std::to_string(timing_iterations) +
      " iterations (filter + error + J^T e + law + diagnostics; render excluded), cv::setNumThreads(1); "
      "ViSP: vpFeatureLuminance::buildFrom + vpServo::computeControlLaw (DESIRED, pseudo-inverse), 6-DoF "
      "perspective, same frames; success: |x|,|y|,|rz|*w/2 < 0.5 px after the loop, starts x,y in +-30% FOV, "
      "rz in +-10 deg, seeded";
  if (json) {
    std::printf("%s\n", j.dump(1).c_str());
  } else {
    std::printf("servo bench (%s, %dx%d, one core)\n  iteration: %.3f ms (5-DoF parallel LM, L at desired)\n"
                "  current %.3f ms, mean %.3f ms, 6-DoF perspective %.3f ms\n  ViSP: %s\n"
                "  success rate over %d starts: coarse %.2f, plain %.2f\n",
                sc.name.c_str(), column.width, column.height, ms_par, ms_par_cur, ms_par_mean, ms_persp,
                visp.dump().c_str(), starts, double(ok_coarse) / starts, double(ok_plain) / starts);
  }
  return 0;
}

SEMVS_CLI_COMMAND("bench servo", "photometric servo: iteration cost vs ViSP, success rate over far starts",
                  RunBenchServo);

}  // namespace
}  // namespace semvs::servo
