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

// The scene every measure of the bench uses: the goal, the column focused
// there, the feature options and the desired view.
struct BenchScene {
  const sim::Scenario& sc;
  const sim::Microscope& mic;
  Pose6 goal;
  sim::ColumnState column;
  FeatureOptions feature;
  sim::SimImage desired_img;
};

// Cost of one ServoStep per configuration (frames near the goal, the fine
// servo's working regime) and ViSP's on the same frames.
struct IterationCosts {
  double ms_par = 0, ms_par_cur = 0, ms_par_mean = 0, ms_persp = 0;
  nlohmann::json visp;
};

IterationCosts MeasureIterationCosts(const BenchScene& b, int timing_iterations, bool smoke) {
  std::vector<Frame> frames;
  const Pose6& goal = b.goal;
  for (int i = 0; i < 8; ++i) {
    const Pose6 q{goal.x_um + 0.3 * (i - 4), goal.y_um - 0.2 * i, goal.z_um, 0, 0, goal.rz_rad + 0.001 * (i - 4)};
    frames.push_back(b.mic.Render(q, b.column, b.sc.seed + 100 + uint64_t(i)).frame);
  }
  const auto time_cfg = [&](const FeatureOptions& f, JacobianAt at, uint8_t mask) {
    auto d = DesiredImage::Make(b.desired_img.frame, f, b.desired_img.depth_um);
    SEMVS_DEMAND(d.ok(), d.status().ToString());
    ServoOptions o;
    o.jacobian = at;
    o.dof_mask = mask;
    return TimeSteps(frames, *d, o, timing_iterations);
  };
  IterationCosts c;
  c.ms_par = time_cfg(b.feature, JacobianAt::kDesired, kDof5);
  c.ms_par_cur = time_cfg(b.feature, JacobianAt::kCurrent, kDof5);
  c.ms_par_mean = time_cfg(b.feature, JacobianAt::kMean, kDof5);
  FeatureOptions persp = b.feature;
  persp.projection = ProjectionModel::kPerspective;
  persp.focal_px = b.mic.PixelsPerUm(b.column) * b.sc.physics.nominal_wd_mm * 1000.0;
  c.ms_persp = time_cfg(persp, JacobianAt::kDesired, kDof6);
  const double depth_m = (b.feature.camera_T_stage * b.feature.reference_point_stage_um).z() * 1e-6;
  c.visp = RunVispPeer(frames, b.desired_img.frame, persp.focal_px, depth_m, smoke ? 5 : 30);
  return c;
}

struct SuccessFigures {
  int ok_coarse = 0, ok_plain = 0;
  std::vector<double> its_coarse, its_plain;
  double loop_s = 0;
};

// Success rate: x-y uniform within +-30 % of the field of view, theta_z
// within +-10 deg; 5 DoF, LM at the desired pose, noisy renders.
SuccessFigures MeasureSuccessRate(const BenchScene& b, int starts, int max_iterations) {
  const double fov_um = b.column.width / b.mic.PixelsPerUm(b.column);
  std::mt19937_64 rng(20260101);
  std::uniform_real_distribution<double> uxy(-0.3 * fov_um, 0.3 * fov_um), urz(-10 * kDegToRad, 10 * kDegToRad);
  SuccessFigures f;
  const auto t_start = std::chrono::steady_clock::now();
  for (int s = 0; s < starts; ++s) {
    const Pose6 offset{uxy(rng), uxy(rng), 0, 0, 0, urz(rng)};
    const Pose6 start = Pose6::FromVector(b.goal.AsVector() + offset.AsVector());
    for (bool coarse : {true, false}) {
      ServoOptions o;
      o.gain = 0.6;
      o.coarse.enabled = coarse;
      ClosedLoopOptions loop;
      loop.max_iterations = max_iterations;
      loop.record = false;
      loop.seed = b.sc.seed + 7919 * uint64_t(s + 1);
      auto r = RunClosedLoop(b.mic, b.goal, start, b.feature, o, loop);
      const bool ok = r.ok() && r->success;
      (coarse ? f.ok_coarse : f.ok_plain) += ok;
      if (r.ok()) (coarse ? f.its_coarse : f.its_plain).push_back(r->iterations);
    }
  }
  f.loop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return f;
}

struct ServoBenchArgs {
  bool smoke = false, json = false;
  std::string scenario_name = "thesis-sem-1000x";
  int starts = 50, max_iterations = 60, timing_iterations = 200;
};

nlohmann::json BenchServoJson(const ServoBenchArgs& a, const BenchScene& b, const IterationCosts& c,
                              const SuccessFigures& f) {
  nlohmann::json j;
  j["jacobian_fd_agreement"] = JacobianFdAgreement(a.smoke);
  j["bench"] = "servo";
  // Simulator truths handed to the servo here: the desired view's true depth
  // (DesiredImage, RunClosedLoop's use_depth) and the column focused at the goal.
  j["uses_truth"] = nlohmann::json::array({"height_map", "in_focus_wd"});
  j["smoke"] = a.smoke;
  j["scenario"] = b.sc.name;
  j["image_size"] = {b.column.width, b.column.height};
  j["threads"] = 1;
  j["iteration_ms"] = c.ms_par;
  j["iteration_ms_by_config"] = {{"parallel5_lm_desired", c.ms_par},
                                 {"parallel5_lm_current", c.ms_par_cur},
                                 {"parallel5_lm_mean", c.ms_par_mean},
                                 {"perspective6_lm_desired", c.ms_persp}};
  j["visp"] = c.visp;
  if (c.visp.value("available", false)) {
    j["visp_iteration_ms"] = c.visp["visp_servo_ms"];
    j["visp_lm_iteration_ms"] = c.visp["visp_lm_ms"];
  } else {
    j["visp_iteration_ms"] = nullptr;
  }
  j["success_rate"] = {{"coarse", double(f.ok_coarse) / a.starts}, {"plain", double(f.ok_plain) / a.starts}};
  j["starts"] = a.starts;
  j["max_iterations"] = a.max_iterations;
  j["median_iterations"] = {{"coarse", Median(f.its_coarse)}, {"plain", Median(f.its_plain)}};
  j["success_rate_wall_s"] = f.loop_s;
  j["method"] =
      "ServoStep median over " + std::to_string(a.timing_iterations) +
      " iterations (filter + error + J^T e + law + diagnostics; render excluded), cv::setNumThreads(1); "
      "ViSP: vpFeatureLuminance::buildFrom + vpServo::computeControlLaw (DESIRED, pseudo-inverse), 6-DoF "
      "perspective, same frames; success: |x|,|y|,|rz|*w/2 < 0.5 px after the loop, starts x,y in +-30% FOV, "
      "rz in +-10 deg, seeded";
  return j;
}

int RunBenchServo(int argc, char** argv) {
  CLI::App app{"Photometric servo benchmark: iteration cost (ours vs ViSP 3.5) and success rate over far starts"};
  ServoBenchArgs a;
  app.add_flag("--smoke", a.smoke, "a run of a few seconds (256 px, 3 starts)");
  app.add_flag("--json", a.json, "print one JSON object");
  app.add_option("--scenario", a.scenario_name, "scenario (parallel projection)");
  app.add_option("--starts", a.starts, "random starts for the success rate")->check(CLI::Range(1, 1000));
  app.add_option("--max-iterations", a.max_iterations, "iteration limit per start")->check(CLI::Range(1, 10000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  cv::setNumThreads(1);  // one core: the figure the issue asks for
  sim::Scenario sc = sim::LoadScenario(a.scenario_name);
  if (a.smoke) {
    sc.column.width = 256;
    sc.column.height = 256;
    a.starts = std::min(a.starts, 3);
    a.max_iterations = std::min(a.max_iterations, 30);
    a.timing_iterations = 30;
  }
  const sim::Microscope mic(sc);
  const Pose6 goal = sc.goal_pose;
  const sim::ColumnState column = LoopColumn(mic, goal);
  const BenchScene b{sc, mic, goal, column, FeatureOptionsFor(mic, goal), mic.Render(goal, column, sc.seed)};
  auto desired = DesiredImage::Make(b.desired_img.frame, b.feature, b.desired_img.depth_um);
  if (!desired.ok()) {
    std::fprintf(stderr, "semvs bench servo: %s\n", desired.status().ToString().c_str());
    return 1;
  }
  const IterationCosts c = MeasureIterationCosts(b, a.timing_iterations, a.smoke);
  const SuccessFigures f = MeasureSuccessRate(b, a.starts, a.max_iterations);
  if (a.json) {
    std::printf("%s\n", BenchServoJson(a, b, c, f).dump(1).c_str());
  } else {
    std::printf("servo bench (%s, %dx%d, one core)\n  iteration: %.3f ms (5-DoF parallel LM, L at desired)\n"
                "  current %.3f ms, mean %.3f ms, 6-DoF perspective %.3f ms\n  ViSP: %s\n"
                "  success rate over %d starts: coarse %.2f, plain %.2f\n",
                sc.name.c_str(), column.width, column.height, c.ms_par, c.ms_par_cur, c.ms_par_mean, c.ms_persp,
                c.visp.dump().c_str(), a.starts, double(f.ok_coarse) / a.starts, double(f.ok_plain) / a.starts);
  }
  return 0;
}

SEMVS_CLI_COMMAND("bench servo", "photometric servo: iteration cost vs ViSP, success rate over far starts",
                  RunBenchServo);

}  // namespace
}  // namespace semvs::servo
