// `semvs demo`: the main job. Launches stage, imaging, dfd, servo, autofocus
// and supervisor as separate processes on the loopback profile, then, as a
// client of the supervisor: autofocus, teach the goal (the height map measured
// there by dfd: no simulator truth for it unless --height-map truth, a labelled
// diagnostic), move to the scenario's start offset, position; prints progress
// and a summary next to the thesis's figures, where every prior came from
// (`priors`, `uses_truth`), and leaves the run report in --out.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <thread>
#include <unistd.h>

#include "report/report.h"
#include "pose_json.h"
#include "semvs/cli/command.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/signals.h"
#include "semvs/dds/topics.h"
#include "semvs/imaging/sim.h"
#include "semvs/launcher/launcher.h"
#include "semvs/security/pki.h"

#include <opencv2/imgcodecs.hpp>

namespace semvs::supervisor {
namespace {

using namespace std::chrono_literals;
using SupClient = dds::Client<msg::SupervisorRequest, msg::SupervisorReply>;

struct Timing {
  double acquire = 0, servo = 0, dfd = 0, supervisor = 0, frame_path = 0;
  int n = 0;
};

// Sends one request and waits for its final reply, printing status lines.
Result<msg::SupervisorReply> Run(SupClient& client, dds::Reader<msg::SupervisorStatus>& status,
                                 msg::SupervisorRequest req, const char* what, bool quiet, Timing* timing,
                                 std::chrono::seconds timeout) {
  uint64_t id = 0;
  Result<msg::SupervisorReply> r = Status(StatusCode::kTimeout, "");
  try {
    r = client.Call(req, 20s, &id);
  } catch (const std::runtime_error& e) {
    return Status(StatusCode::kFailed, std::string(what) + ": " + e.what());
  }
  if (!r.ok()) return r.status();
  if (!quiet) std::fprintf(stderr, "[demo] %s ...\n", what);
  const auto deadline = dds::Clock::now() + timeout;
  while (r->status().code() == msg::REPLY_ACCEPTED) {
    msg::SupervisorStatus s;
    dds::SampleInfo info;
    while (status.TakeNext(&s, &info)) {
      if (!info.valid_data) continue;
      if (timing && s.iteration() > 0 && s.acquire_ms() > 0) {
        timing->acquire += s.acquire_ms();
        timing->servo += s.servo_ms();
        timing->dfd += s.dfd_ms();
        timing->supervisor += s.supervisor_ms();
        timing->frame_path += s.frame_path_ms();
        ++timing->n;
      }
      if (!quiet && (s.iteration() % 10 == 0 || !s.message().empty()))
        std::fprintf(stderr, "  %-32s it %4u  e/px %6.2f  err x %8.3f y %8.3f z %8.2f um  rz %8.4f deg  %s\n",
                     s.phase().c_str(), s.iteration(), s.error_norm(), s.error().x_um(), s.error().y_um(),
                     s.error().z_um(), s.error().rz_rad() * kRadToDeg, s.message().c_str());
    }
    if (dds::TerminationRequested()) return Cancelled("interrupted");
    if (dds::Clock::now() > deadline) return Timeout(std::string(what) + " took too long");
    // Any final reply, with its body: a run that did not converge still
    // reports where it ended (WaitReply would keep only the message).
    Result<msg::SupervisorReply> next = Status(StatusCode::kTimeout, "");
    try {
      next = client.WaitReplyAny(id, 250ms);
    } catch (const std::runtime_error& e) {
      return Status(StatusCode::kFailed, std::string(what) + ": " + e.what());
    }
    if (next.ok()) r = next;
    else if (next.status().code() != StatusCode::kTimeout) return next.status();
  }
  return r;
}

// Where the servo's height map comes from, and the service options that say so.
struct HeightMapPlan {
  std::string kind;                   // measured, truth, off, file
  std::string note;                   // for the summary
  std::vector<std::string> servo_args, supervisor_args;
};

// The simulator's noise-free depth at the goal, written to <out>/height_map_TRUTH.tiff
// (--height-map truth: a diagnostic, never the default).
Result<HeightMapPlan> TruthHeightMap(const sim::Scenario& scn, const std::string& out_abs) {
  HeightMapPlan p{"truth", "DIAGNOSTIC: the simulator's true depth at the goal", {}, {}};
  const sim::Microscope mic(scn);
  const cv::Mat depth = mic.RenderNoiseFree(scn.goal_pose, scn.column).depth_um;
  const std::string file = out_abs + "/height_map_TRUTH.tiff";
  if (!cv::imwrite(file, depth)) return Failed("cannot write " + file);
  p.servo_args = {"--set", "height_map=" + file};
  p.supervisor_args = {"--set", "teach_depth_map=off", "--set",
                       "priors_note=DIAGNOSTIC run (semvs demo --height-map truth) - the servo's height map is the "
                       "simulator's true depth at the goal, not a measurement."};
  return p;
}

// --height-map: measured (default; parallel projection only, where the relief
// makes θx, θy observable), truth, off, or a TIFF of Z_c (µm).
Result<HeightMapPlan> PlanHeightMap(const std::string& arg, const sim::Scenario& scn, const std::string& out_abs) {
  const bool parallel = scn.column.projection == sim::Projection::kParallel;
  if (arg == "auto")
    return InvalidInput("--height-map auto is gone: say measured (the default) or truth (the simulator's, a diagnostic)");
  if (arg == "truth") {
    if (!parallel) return InvalidInput("--height-map truth: the scenario's projection is perspective (no height map used)");
    return TruthHeightMap(scn, out_abs);
  }
  if (arg == "off" || (arg == "measured" && !parallel))
    return HeightMapPlan{"off", parallel ? "none: rx, ry unobservable with the parallel model, held"
                                         : "none: perspective model (depth from the working distance)",
                         {}, {"--set", "teach_depth_map=off"}};
  if (arg == "measured")
    return HeightMapPlan{"measured", "measured at teach (dfd focus sweep, rt/semvs/dfd/depth_map)",
                         {"--set", "height_map_source=topic"}, {"--set", "teach_depth_map=on"}};
  const std::string file = std::filesystem::absolute(arg).string();
  if (!std::filesystem::is_regular_file(file)) return InvalidInput("--height-map: no file " + file);
  return HeightMapPlan{"file", file, {"--set", "height_map=" + file}, {"--set", "teach_depth_map=off"}};
}

// The value of `key=` among a service's --set arguments, if given.
std::optional<std::string> SetValue(const std::vector<std::string>& args, const std::string& key) {
  for (const auto& a : args)
    if (a.rfind(key + "=", 0) == 0) return a.substr(key.size() + 1);
  return std::nullopt;
}

// The JSON `priors` and `uses_truth` of the run: the height map (from the
// plan and the teach reply), the optics (what the services were given), the
// camera-to-stage transform (the servo's words at teach).
nlohmann::json Priors(const HeightMapPlan& plan, const msg::SupervisorReply& teach,
                      const launcher::LaunchOptions& lo, nlohmann::json* uses_truth) {
  nlohmann::json hm{{"source", plan.kind}, {"servo", teach.height_map_source()}};
  if (plan.kind == "measured") {
    hm["source"] = teach.height_map_measured() ? "measured: dfd focus sweep at teach" : "measured: none arrived";
    hm["coverage"] = teach.height_map_coverage();
    hm["sweep_frames"] = teach.height_map_frames();
    hm["sweep_s"] = teach.height_map_sweep_s();
  } else if (plan.kind == "truth") {
    hm["source"] = "truth: the simulator's depth at the goal (diagnostic)";
    uses_truth->push_back("height_map");
  } else if (plan.kind == "file") {
    hm["source"] = "file: " + plan.note;
  } else {
    hm["source"] = "none";
  }
  // Autofocus learns its depth of field (its own WD sweep); the supervisor's
  // G-peak step still comes from its aperture_radius_um option, whose default
  // (90 um) is the simulator's column: that is a prior, not a measurement.
  nlohmann::json optics{{"source", "autofocus: learned from its own WD sweep; supervisor: its aperture_radius_um "
                                   "option (default 90 um, the simulated column's; not learned)"}};
  uses_truth->push_back("optics: the supervisor's default aperture equals the simulated column's");
  auto find = [&](const char* svc) {
    auto it = lo.service_args.find(svc);
    return it == lo.service_args.end() ? std::nullopt : SetValue(it->second, "aperture_radius_um");
  };
  if (auto sup = find("supervisor"), af = find("autofocus"); sup || af) {
    optics["source"] = "given: the scenario's aperture_radius_um";
    optics["aperture_radius_um"] = std::stod(sup ? *sup : *af);
    optics["given_to"] = nlohmann::json::array();
    if (sup) optics["given_to"].push_back("supervisor");
    if (af) optics["given_to"].push_back("autofocus");
    uses_truth->push_back("optics");
  }
  const std::string cts = teach.camera_t_stage_source();
  nlohmann::json ct{{"source", cts.rfind("calibrated", 0) == 0 ? "calibrated" : "nominal"}, {"servo", cts}};
  return {{"height_map", hm}, {"optics", optics}, {"camera_T_stage", ct}};
}

int RunDemo(int argc, char** argv) {
  CLI::App app{"the main job: simulated hybrid 6-DoF positioning, end to end, with its report", "semvs demo"};
  std::string scenario = "thesis-sem-1000x";
  std::string out = "semvs-demo";
  bool json = false, quiet = false, no_autofocus = false, no_coarse = false, secure = false;
  int max_iterations = 300;
  uint64_t seed = 0;
  std::string mode = "step", height_map = "measured", law = "hybrid";
  app.add_option("--scenario", scenario, "scenario (deploy/scenarios)")->capture_default_str();
  app.add_option("--out", out, "output folder (report, logs)")->capture_default_str();
  app.add_option("--max-iterations", max_iterations, "iteration limit")->capture_default_str()->check(CLI::Range(1, 5000));
  app.add_flag("--no-autofocus", no_autofocus, "skip the autofocus phase");
  app.add_flag("--no-coarse", no_coarse, "no coarse alignment before the fine servo (the thesis's plain law)");
  app.add_option("--mode", mode, "step (move, settle, scan) or continuous (velocity streaming)")
      ->capture_default_str()
      ->check(CLI::IsMember({"step", "continuous"}));
  app.add_option("--law", law, "hybrid (intensity + gradient, thesis ch. 5) or pose (x, y, rz from the tracker service)")
      ->capture_default_str()
      ->check(CLI::IsMember({"hybrid", "pose"}));
  app.add_option("--height-map", height_map,
                 "sample height map for the servo: measured (at teach, by dfd's focus sweep), truth (DIAGNOSTIC: "
                 "the simulator's true depth at the goal), off, or a 32-bit float TIFF of Z_c in um")
      ->capture_default_str();
  app.add_option("--seed", seed, "imaging noise seed (0: the scenario's)")->capture_default_str();
  app.add_flag("--json", json, "print the summary as JSON");
  app.add_flag("--quiet", quiet, "no progress lines");
  app.add_flag("--secure", secure,
               "DDS-Security on: --security DIR / $SEMVS_SECURITY, else a fresh directory in <out>/security");
  CLI11_PARSE(app, argc, argv);

  const sim::Scenario scn = sim::LoadScenario(scenario);  // validates the name
  const auto out_abs = std::filesystem::absolute(out).string();
  std::filesystem::create_directories(out_abs);
  dds::InstallTerminationHandlers();
  const std::string security_dir = secure ? security::EnsureDemoSecurity(out_abs) : dds::DefaultSecurityDir();
  const auto t0 = dds::Clock::now();

  launcher::Deployment d = launcher::Select(
      launcher::LoadDeployment(SourceRoot() + "/deploy/local.yaml", cli::BinaryDir()),
      law == "pose" ? std::vector<std::string>{"stage", "imaging", "dfd", "servo", "autofocus", "tracker", "supervisor"}
                    : std::vector<std::string>{"stage", "imaging", "dfd", "servo", "autofocus", "supervisor"});
  launcher::LaunchOptions lo;
  lo.domain_id = dds::DefaultDomainId() ? dds::DefaultDomainId() : static_cast<uint32_t>(100 + getpid() % 100);
  lo.log_dir = out_abs + "/logs";
  lo.verbose = !quiet;
  lo.service_args["imaging"] = {"--scenario", scenario, "--set", "seed=" + std::to_string(seed)};
  // Only imaging is given the scenario (and with it the column's optics):
  // autofocus learns the depth of field from its own sweep, dfd from its
  // training sweep (docs/autofocus.md, docs/dfd.md).
  lo.service_args["supervisor"] = {"--set", "scenario=" + scenario, "--set", "report_dir=" + out_abs,
                                   "--set", "max_iterations=" + std::to_string(max_iterations)};
  // The sample's height map: what makes θx, θy observable under the parallel
  // model. By default measured at teach (HeightMapPlan); the simulator's truth
  // only when asked for, and labelled a diagnostic everywhere.
  auto plan = PlanHeightMap(height_map, scn, out_abs);
  if (!plan.ok()) {
    std::fprintf(stderr, "semvs demo: %s\n", plan.status().message().c_str());
    return 2;
  }
  // The servo's projection model and cM_F follow the scenario's column.
  lo.service_args["servo"] = {
      "--set", std::string("projection=") + (scn.column.projection == sim::Projection::kParallel ? "parallel" : "perspective"),
      "--set", "nominal_wd_mm=" + std::to_string(scn.physics.nominal_wd_mm)};
  for (const auto& a : plan->servo_args) lo.service_args["servo"].push_back(a);
  for (const auto& a : plan->supervisor_args) lo.service_args["supervisor"].push_back(a);
  launcher::Launcher l(d, lo);
  if (Status s = l.StartAll(); !s.ok()) {
    std::fprintf(stderr, "semvs demo: %s\n", s.message().c_str());
    return 1;
  }
  SupClient client(l.participant(), dds::topics::kSupervisorRequest);
  // A supervisor that dies or hangs mid-run is named within its health
  // lease (1 s), not after the run's timeout.
  client.SetWaitCheck([&l] {
    if (!l.health().IsHealthy("supervisor"))
      throw std::runtime_error("the supervisor service is gone (no health within its 1 s lease)");
  });
  auto status = l.participant().MakeReader<msg::SupervisorStatus>(dds::topics::kSupervisorStatus, dds::qos::kCommand);
  status->WaitForMatch(1, 10s);

  msg::SupervisorRequest req;
  if (!no_autofocus) {
    req.kind(msg::SUP_AUTOFOCUS);
    auto r = Run(client, *status, req, "autofocus", quiet, nullptr, 180s);
    if (!r.ok() || r->status().code() != msg::REPLY_OK) {
      std::fprintf(stderr, "semvs demo: autofocus: %s\n",
                   r.ok() ? r->status().message().c_str() : r.status().ToString().c_str());
      return 1;
    }
    if (!quiet) std::fprintf(stderr, "[demo] %s\n", r->status().message().c_str());
  }
  req.kind(msg::SUP_TEACH);
  auto taught = Run(client, *status, req, "teach the goal", quiet, nullptr, 60s);
  if (!taught.ok() || taught->status().code() != msg::REPLY_OK) {
    std::fprintf(stderr, "semvs demo: teach: %s\n",
                 taught.ok() ? taught->status().message().c_str() : taught.status().ToString().c_str());
    return 1;
  }
  if (!quiet) std::fprintf(stderr, "[demo] %s\n", taught->status().message().c_str());
  req.kind(msg::SUP_POSITION);
  req.move_to_start(true);
  req.start_offset(dds::ToMsg(scn.start_offset));
  req.max_iterations(static_cast<uint32_t>(max_iterations));
  req.coarse(!no_coarse);
  req.mode(mode);
  req.law(law);
  Timing timing;
  auto pos = Run(client, *status, req, "position from the start offset", quiet, &timing, 600s);
  const double wall = std::chrono::duration<double>(dds::Clock::now() - t0).count();
  if (!pos.ok() && pos.status().code() != StatusCode::kFailed) {
    std::fprintf(stderr, "semvs demo: position: %s\n", pos.status().ToString().c_str());
    return 1;
  }
  l.StopAll();
  const bool converged = pos.ok() && pos->status().code() == msg::REPLY_OK && pos->converged();
  const Pose6 fin = pos.ok() ? dds::FromMsg(pos->final_error()) : Pose6{};
  const std::string message = pos.ok() ? pos->status().message() : pos.status().message();
  const ThesisFigures thesis = ThesisFiguresFor(scenario);
  const int n = std::max(1, timing.n);
  nlohmann::json uses_truth = nlohmann::json::array();
  const nlohmann::json priors = Priors(*plan, *taught, lo, &uses_truth);
  const std::string report = out_abs + "/run-1/index.html";
  if (json) {
    nlohmann::json j{{"scenario", scenario},
                     {"converged", converged},
                     {"iterations", pos.ok() ? pos->iterations() : 0},
                     {"final_error", PoseJson(fin)},
                     {"wall_s", wall},
                     {"timing_ms",
                      {{"acquire", timing.acquire / n}, {"servo", timing.servo / n}, {"dfd", timing.dfd / n},
                       {"supervisor", timing.supervisor / n}, {"frame_path", timing.frame_path / n}}},
                     {"report", report},
                     {"mode", mode},
                     {"law", law},
                     {"coarse", !no_coarse},
                     {"height_map", plan->note},
                     {"priors", priors},
                     {"uses_truth", uses_truth},
                     {"secure", !security_dir.empty()},
                     {"seed", seed},
                     {"message", message}};
    if (thesis.present) j["thesis"] = {{"source", thesis.source}, {"final_error", PoseJson(thesis.final_error)}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("\nsemvs demo — %s: %s\n", scenario.c_str(), message.c_str());
    std::printf("  %-52s %9s %9s %9s %10s %10s %10s\n", "final error", "x um", "y um", "z um", "rx deg", "ry deg",
                "rz deg");
    auto row = [](const std::string& name, const Pose6& p) {
      std::printf("  %-52s %9.4f %9.4f %9.3f %10.5f %10.5f %10.5f\n", name.c_str(), p.x_um, p.y_um, p.z_um,
                  p.rx_rad * kRadToDeg, p.ry_rad * kRadToDeg, p.rz_rad * kRadToDeg);
    };
    row("start offset", scn.start_offset);
    row(plan->kind == "truth" ? "semvs (simulated SEM, TRUE map)" : "semvs (simulated SEM)", fin);
    if (thesis.present) row(thesis.source.substr(0, 52), thesis.final_error);
    std::printf("  iterations %u, wall time %.1f s (services, autofocus, teach and positioning)\n",
                pos.ok() ? pos->iterations() : 0, wall);
    std::printf("  per iteration: acquire %.1f ms, servo %.1f ms, dfd %.1f ms, supervisor %.2f ms (over DDS)\n",
                timing.acquire / n, timing.servo / n, timing.dfd / n, timing.supervisor / n);
    std::printf("  law %s, mode %s, coarse alignment %s\n", law.c_str(), mode.c_str(), no_coarse ? "off" : "on");
    std::printf("  priors: height map %s (servo: %s)\n", priors["height_map"]["source"].get<std::string>().c_str(),
                taught->height_map_source().c_str());
    if (plan->kind == "measured")
      std::printf("          coverage %.4f over %u sweep frames, %.1f s\n", taught->height_map_coverage(),
                  taught->height_map_frames(), taught->height_map_sweep_s());
    std::printf("          optics %s; camera_T_stage %s\n", priors["optics"]["source"].get<std::string>().c_str(),
                taught->camera_t_stage_source().c_str());
    if (!uses_truth.empty())
      std::printf("  USES SIMULATOR TRUTH: %s%s\n", uses_truth.dump().c_str(),
                  plan->kind == "truth" ? " (DIAGNOSTIC run: --height-map truth)" : "");
    std::printf("  DDS-Security: %s\n", security_dir.empty() ? "off" : security_dir.c_str());
    std::printf("  report: %s\n", report.c_str());
  }
  return converged ? 0 : 1;
}

SEMVS_CLI_COMMAND("demo", "the main job: simulated hybrid 6-DoF positioning with its report", RunDemo);

}  // namespace
}  // namespace semvs::supervisor
