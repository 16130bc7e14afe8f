// `semvs demo`: the main job. Launches stage, imaging, dfd, servo, autofocus
// and supervisor as separate processes on the loopback profile, then, as a
// client of the supervisor: autofocus, teach the goal (the height map measured
// there by dfd: no simulator truth for it unless --height-map truth, a labelled
// diagnostic), move to the scenario's start offset, position; prints progress
// and a summary next to the thesis's figures, where every prior came from
// (`priors`, `uses_truth`), and leaves the run report in --out.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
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

#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <opencv2/imgcodecs.hpp>

namespace semvs::supervisor {
namespace {

using namespace std::chrono_literals;
using SupClient = dds::Client<msg::SupervisorRequest, msg::SupervisorReply>;

// Per-iteration timings of the POSITION run, from SupervisorStatus (docs/supervisor.md, "Timing").
struct Timing {
  double acquire = 0, servo = 0, dfd = 0, supervisor = 0, frame_path = 0;
  double servo_compute = 0, dfd_compute = 0, frame_receipt = 0;
  std::vector<double> frame_to_command;  // frames whose stage command was sent
  int n = 0;
  void Add(const msg::SupervisorStatus& s) {
    acquire += s.acquire_ms();
    servo += s.servo_ms();
    dfd += s.dfd_ms();
    supervisor += s.supervisor_ms();
    frame_path += s.frame_path_ms();
    servo_compute += s.servo_compute_ms();
    dfd_compute += s.dfd_compute_ms();
    frame_receipt += s.frame_receipt_ms();
    if (s.frame_to_command_ms() >= 0) frame_to_command.push_back(s.frame_to_command_ms());
    ++n;
  }
};

// The q-quantile (nearest rank) of `v`; 0 when empty.
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, k > 0 ? k - 1 : 0)];
}

// timing_ms: per iteration, means (ms). compute: each service's own
// processing of the frame; transport: imaging's publish → the servo and the
// supervisor received the frame, and the servo's output ready → received;
// waiting: what the supervisor spent blocked (imaging's scan after the grab,
// the analyses after the frame); frame_to_command_ms: imaging's publish →
// the stage command for that frame sent (the loop's latency).
nlohmann::json TimingJson(const Timing& t) {
  const double n = std::max(1, t.n);
  const double servo_out = (t.frame_receipt + t.servo - t.frame_path - t.servo_compute) / n;
  return {{"acquire", t.acquire / n}, {"servo", t.servo / n}, {"dfd", t.dfd / n}, {"supervisor", t.supervisor / n},
          {"frame_path", t.frame_path / n},
          {"compute", {{"servo", t.servo_compute / n}, {"dfd", t.dfd_compute / n}, {"supervisor", t.supervisor / n}}},
          {"transport",
           {{"frame_to_servo", t.frame_path / n}, {"frame_to_supervisor", t.frame_receipt / n},
            {"servo_output_to_supervisor", servo_out}}},
          {"waiting", {{"imaging_scan", (t.acquire - t.frame_receipt) / n}, {"analyses_after_frame", t.dfd / n}}},
          {"frame_to_command_ms",
           {{"p50", Quantile(t.frame_to_command, 0.5)}, {"p99", Quantile(t.frame_to_command, 0.99)},
            {"n", t.frame_to_command.size()}}}};
}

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
  const auto drain = [&] {
    msg::SupervisorStatus s;
    dds::SampleInfo info;
    while (status.TakeNext(&s, &info)) {
      if (!info.valid_data) continue;
      if (timing && s.iteration() > 0 && s.acquire_ms() > 0) timing->Add(s);
      if (!quiet && (s.iteration() % 10 == 0 || !s.message().empty()))
        std::fprintf(stderr, "  %-32s it %4u  e/px %6.2f  err x %8.3f y %8.3f z %8.2f um  rz %8.4f deg  %s\n",
                     s.phase().c_str(), s.iteration(), s.error_mean_abs(), s.error().x_um(), s.error().y_um(),
                     s.error().z_um(), s.error().rz_rad() * kRadToDeg, s.message().c_str());
    }
  };
  while (r->status().code() == msg::REPLY_ACCEPTED) {
    drain();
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
  drain();  // the run's last statuses (sent before its final reply)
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
// plan and the teach reply), the optics (the teach reply: the dfd's learned
// model or a configured aperture), the camera-to-stage transform (the
// servo's words at teach).
nlohmann::json HeightMapPrior(const HeightMapPlan& plan, const msg::SupervisorReply& teach, nlohmann::json* uses_truth) {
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
  return hm;
}

// The supervisor's optics (G-peak and z step sizes) as its teach reply says;
// autofocus learns its own depth of field (its WD sweep). A scenario's
// aperture given to a service is a truth.
nlohmann::json OpticsPrior(const msg::SupervisorReply& teach, const launcher::LaunchOptions& lo,
                           nlohmann::json* uses_truth) {
  nlohmann::json optics{{"source", teach.optics_source()},
                        {"figure",
                         {{"aperture_radius_um", teach.optics_aperture_radius_um()},
                          {"aperture_radius_std_um", teach.optics_aperture_radius_std_um()},
                          {"depth_of_field_um", teach.optics_depth_of_field_um()},
                          {"depth_of_field_std_um", teach.optics_depth_of_field_std_um()}}},
                        {"autofocus", "learned from its own WD sweep (or the dfd model)"}};
  auto find = [&](const char* svc) {
    auto it = lo.service_args.find(svc);
    return it == lo.service_args.end() ? std::nullopt : SetValue(it->second, "aperture_radius_um");
  };
  if (auto sup = find("supervisor"), af = find("autofocus"); sup || af) {
    optics["given_to"] = nlohmann::json::array();
    if (sup) optics["given_to"].push_back("supervisor");
    if (af) optics["given_to"].push_back("autofocus");
    uses_truth->push_back("optics");
  } else if (teach.optics_source().rfind("learned", 0) != 0) {
    uses_truth->push_back("optics: not learned (" + teach.optics_source() + ")");
  }
  return optics;
}

nlohmann::json Priors(const HeightMapPlan& plan, const msg::SupervisorReply& teach,
                      const launcher::LaunchOptions& lo, nlohmann::json* uses_truth) {
  const std::string cts = teach.camera_t_stage_source();
  nlohmann::json ct{{"source", cts.rfind("calibrated", 0) == 0 ? "calibrated" : "nominal"}, {"servo", cts}};
  return {{"height_map", HeightMapPrior(plan, teach, uses_truth)},
          {"optics", OpticsPrior(teach, lo, uses_truth)},
          {"camera_T_stage", ct}};
}

struct DemoArgs {
  std::string scenario = "thesis-sem-1000x";
  std::string out = "semvs-demo";
  bool json = false, quiet = false, no_autofocus = false, no_coarse = false, secure = false;
  int max_iterations = 300;
  uint64_t seed = 0;
  std::string mode = "step", height_map = "measured", law = "hybrid";
};

void AddDemoOptions(CLI::App& app, DemoArgs& a) {
  app.add_option("--scenario", a.scenario, "scenario (deploy/scenarios)")->capture_default_str();
  app.add_option("--out", a.out, "output folder (report, logs)")->capture_default_str();
  app.add_option("--max-iterations", a.max_iterations, "iteration limit")->capture_default_str()->check(CLI::Range(1, 5000));
  app.add_flag("--no-autofocus", a.no_autofocus, "skip the autofocus phase");
  app.add_flag("--no-coarse", a.no_coarse, "no coarse alignment before the fine servo (the thesis's plain law)");
  app.add_option("--mode", a.mode, "step (move, settle, scan) or continuous (velocity streaming)")
      ->capture_default_str()
      ->check(CLI::IsMember({"step", "continuous"}));
  app.add_option("--law", a.law, "hybrid (intensity + gradient, thesis ch. 5) or pose (x, y, rz from the tracker service)")
      ->capture_default_str()
      ->check(CLI::IsMember({"hybrid", "pose"}));
  app.add_option("--height-map", a.height_map,
                 "sample height map for the servo: measured (at teach, by dfd's focus sweep), truth (DIAGNOSTIC: "
                 "the simulator's true depth at the goal), off, or a 32-bit float TIFF of Z_c in um")
      ->capture_default_str();
  app.add_option("--seed", a.seed, "imaging noise seed (0: the scenario's)")->capture_default_str();
  app.add_flag("--json", a.json, "print the summary as JSON");
  app.add_flag("--quiet", a.quiet, "no progress lines");
  app.add_flag("--secure", a.secure,
               "DDS-Security on: --security DIR / $SEMVS_SECURITY, else a fresh directory in <out>/security");
}

// The services and their arguments. Only imaging is given the scenario (and
// with it the column's optics): autofocus learns the depth of field from its
// own sweep, dfd from its training sweep, the supervisor from dfd's model
// (docs/autofocus.md, docs/dfd.md, docs/supervisor.md).
launcher::LaunchOptions DemoLaunchOptions(const DemoArgs& a, const sim::Scenario& scn, const std::string& out_abs,
                                          const HeightMapPlan& plan) {
  launcher::LaunchOptions lo;
  lo.domain_id = dds::DefaultDomainId() ? dds::DefaultDomainId() : static_cast<uint32_t>(100 + getpid() % 100);
  lo.log_dir = out_abs + "/logs";
  lo.verbose = !a.quiet;
  lo.service_args["imaging"] = {"--scenario", a.scenario, "--set", "seed=" + std::to_string(a.seed)};
  lo.service_args["supervisor"] = {"--set", "scenario=" + a.scenario, "--set", "report_dir=" + out_abs,
                                   "--set", "max_iterations=" + std::to_string(a.max_iterations)};
  // The servo's projection model and cM_F follow the scenario's column.
  lo.service_args["servo"] = {
      "--set", std::string("projection=") + (scn.column.projection == sim::Projection::kParallel ? "parallel" : "perspective"),
      "--set", "nominal_wd_mm=" + std::to_string(scn.physics.nominal_wd_mm)};
  // The sample's height map: what makes θx, θy observable under the parallel
  // model. By default measured at teach (HeightMapPlan); the simulator's truth
  // only when asked for, and labelled a diagnostic everywhere.
  for (const auto& s : plan.servo_args) lo.service_args["servo"].push_back(s);
  for (const auto& s : plan.supervisor_args) lo.service_args["supervisor"].push_back(s);
  return lo;
}

// What the demo's requests brought back.
struct DemoRun {
  msg::SupervisorReply taught;
  Result<msg::SupervisorReply> pos = Status(StatusCode::kFailed, "not run");
  Timing timing;
};

// A request that must end REPLY_OK; prints why not and returns false.
bool RunOk(SupClient& client, dds::Reader<msg::SupervisorStatus>& status, const msg::SupervisorRequest& req,
           const char* what, const char* name, bool quiet, std::chrono::seconds timeout, msg::SupervisorReply* out) {
  auto r = Run(client, status, req, what, quiet, nullptr, timeout);
  if (!r.ok() || r->status().code() != msg::REPLY_OK) {
    std::fprintf(stderr, "semvs demo: %s: %s\n", name,
                 r.ok() ? r->status().message().c_str() : r.status().ToString().c_str());
    return false;
  }
  if (!quiet) std::fprintf(stderr, "[demo] %s\n", r->status().message().c_str());
  *out = *r;
  return true;
}

// Autofocus (unless --no-autofocus), teach, position from the start offset.
// Returns an exit code (0: the run happened, whatever its outcome).
int RunRequests(launcher::Launcher& l, const DemoArgs& a, const sim::Scenario& scn, DemoRun* run) {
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
  msg::SupervisorReply ignored;
  req.kind(msg::SUP_AUTOFOCUS);
  if (!a.no_autofocus && !RunOk(client, *status, req, "autofocus", "autofocus", a.quiet, 180s, &ignored)) return 1;
  req.kind(msg::SUP_TEACH);
  if (!RunOk(client, *status, req, "teach the goal", "teach", a.quiet, 240s, &run->taught)) return 1;
  req.kind(msg::SUP_POSITION);
  req.move_to_start(true);
  req.start_offset(dds::ToMsg(scn.start_offset));
  req.max_iterations(static_cast<uint32_t>(a.max_iterations));
  req.coarse(!a.no_coarse);
  req.mode(a.mode == "continuous" ? msg::SUP_MODE_CONTINUOUS : msg::SUP_MODE_STEP);
  req.law(a.law == "pose" ? msg::SUP_LAW_POSE : msg::SUP_LAW_HYBRID);
  run->pos = Run(client, *status, req, "position from the start offset", a.quiet, &run->timing, 600s);
  if (!run->pos.ok() && run->pos.status().code() != StatusCode::kFailed) {
    std::fprintf(stderr, "semvs demo: position: %s\n", run->pos.status().ToString().c_str());
    return 1;
  }
  return 0;
}

// What the summary prints, JSON or text.
struct DemoSummary {
  bool converged = false;
  Pose6 fin;
  std::string message, report;
  double wall = 0;
  uint32_t iterations = 0;
  ThesisFigures thesis;
  nlohmann::json priors, uses_truth = nlohmann::json::array();
};

DemoSummary Summarize(const DemoArgs& a, const DemoRun& run, const HeightMapPlan& plan,
                      const launcher::LaunchOptions& lo, const std::string& out_abs, double wall) {
  DemoSummary s;
  s.converged = run.pos.ok() && run.pos->status().code() == msg::REPLY_OK && run.pos->converged();
  s.fin = run.pos.ok() ? dds::FromMsg(run.pos->final_error()) : Pose6{};
  s.message = run.pos.ok() ? run.pos->status().message() : run.pos.status().message();
  s.iterations = run.pos.ok() ? run.pos->iterations() : 0;
  s.wall = wall;
  s.thesis = ThesisFiguresFor(a.scenario);
  s.priors = Priors(plan, run.taught, lo, &s.uses_truth);
  s.report = out_abs + "/run-1/index.html";
  return s;
}

void PrintJson(const DemoArgs& a, const DemoSummary& s, const DemoRun& run, const HeightMapPlan& plan,
               const std::string& security_dir) {
  nlohmann::json j{{"scenario", a.scenario},
                   {"converged", s.converged},
                   {"iterations", s.iterations},
                   {"final_error", PoseJson(s.fin)},
                   {"wall_s", s.wall},
                   {"timing_ms", TimingJson(run.timing)},
                   {"report", s.report},
                   {"mode", a.mode},
                   {"law", a.law},
                   {"coarse", !a.no_coarse},
                   {"height_map", plan.note},
                   {"priors", s.priors},
                   {"uses_truth", s.uses_truth},
                   {"secure", !security_dir.empty()},
                   {"seed", a.seed},
                   {"message", s.message}};
  if (s.thesis.present) j["thesis"] = {{"source", s.thesis.source}, {"final_error", PoseJson(s.thesis.final_error)}};
  std::printf("%s\n", j.dump(2).c_str());
}

void PrintText(const DemoArgs& a, const DemoSummary& s, const DemoRun& run, const HeightMapPlan& plan,
               const sim::Scenario& scn, const std::string& security_dir) {
  const Timing& t = run.timing;
  const int n = std::max(1, t.n);
  std::printf("\nsemvs demo — %s: %s\n", a.scenario.c_str(), s.message.c_str());
  std::printf("  %-52s %9s %9s %9s %10s %10s %10s\n", "final error", "x um", "y um", "z um", "rx deg", "ry deg",
              "rz deg");
  auto row = [](const std::string& name, const Pose6& p) {
    std::printf("  %-52s %9.4f %9.4f %9.3f %10.5f %10.5f %10.5f\n", name.c_str(), p.x_um, p.y_um, p.z_um,
                p.rx_rad * kRadToDeg, p.ry_rad * kRadToDeg, p.rz_rad * kRadToDeg);
  };
  row("start offset", scn.start_offset);
  row(plan.kind == "truth" ? "semvs (simulated SEM, TRUE map)" : "semvs (simulated SEM)", s.fin);
  if (s.thesis.present) row(s.thesis.source.substr(0, 52), s.thesis.final_error);
  std::printf("  iterations %u, wall time %.1f s (services, autofocus, teach and positioning)\n", s.iterations, s.wall);
  std::printf("  per iteration: acquire %.1f ms, servo %.1f ms, dfd %.1f ms, supervisor %.2f ms (over DDS)\n",
              t.acquire / n, t.servo / n, t.dfd / n, t.supervisor / n);
  std::printf("  compute: servo %.1f ms, dfd %.1f ms; frame to stage command p50 %.1f ms, p99 %.1f ms\n",
              t.servo_compute / n, t.dfd_compute / n, Quantile(t.frame_to_command, 0.5),
              Quantile(t.frame_to_command, 0.99));
  std::printf("  law %s, mode %s, coarse alignment %s\n", a.law.c_str(), a.mode.c_str(), a.no_coarse ? "off" : "on");
  std::printf("  priors: height map %s (servo: %s)\n", s.priors["height_map"]["source"].get<std::string>().c_str(),
              run.taught.height_map_source().c_str());
  if (plan.kind == "measured")
    std::printf("          coverage %.4f over %u sweep frames, %.1f s\n", run.taught.height_map_coverage(),
                run.taught.height_map_frames(), run.taught.height_map_sweep_s());
  std::printf("          optics %s; camera_T_stage %s\n", s.priors["optics"]["source"].get<std::string>().c_str(),
              run.taught.camera_t_stage_source().c_str());
  if (!s.uses_truth.empty())
    std::printf("  USES SIMULATOR TRUTH: %s%s\n", s.uses_truth.dump().c_str(),
                plan.kind == "truth" ? " (DIAGNOSTIC run: --height-map truth)" : "");
  std::printf("  DDS-Security: %s\n", security_dir.empty() ? "off" : security_dir.c_str());
  std::printf("  report: %s\n", s.report.c_str());
}

int RunDemo(int argc, char** argv) {
  CLI::App app{"the main job: simulated hybrid 6-DoF positioning, end to end, with its report", "semvs demo"};
  DemoArgs a;
  AddDemoOptions(app, a);
  CLI11_PARSE(app, argc, argv);
  // --json: stdout carries the JSON document only; Fast DDS's own log lines
  // (e.g. at the participant's shutdown) go to stderr.
  eprosima::fastdds::dds::Log::ClearConsumers();
  eprosima::fastdds::dds::Log::RegisterConsumer(std::make_unique<eprosima::fastdds::dds::StdoutErrConsumer>());
  const sim::Scenario scn = sim::LoadScenario(a.scenario);  // validates the name
  const auto out_abs = std::filesystem::absolute(a.out).string();
  std::filesystem::create_directories(out_abs);
  dds::InstallTerminationHandlers();
  const std::string security_dir = a.secure ? security::EnsureDemoSecurity(out_abs) : dds::DefaultSecurityDir();
  const auto t0 = dds::Clock::now();
  launcher::Deployment d = launcher::Select(
      launcher::LoadDeployment(SourceRoot() + "/deploy/local.yaml", cli::BinaryDir()),
      a.law == "pose" ? std::vector<std::string>{"stage", "imaging", "dfd", "servo", "autofocus", "tracker", "supervisor"}
                      : std::vector<std::string>{"stage", "imaging", "dfd", "servo", "autofocus", "supervisor"});
  auto plan = PlanHeightMap(a.height_map, scn, out_abs);
  if (!plan.ok()) {
    std::fprintf(stderr, "semvs demo: %s\n", plan.status().message().c_str());
    return 2;
  }
  const launcher::LaunchOptions lo = DemoLaunchOptions(a, scn, out_abs, *plan);
  launcher::Launcher l(d, lo);
  if (Status s = l.StartAll(); !s.ok()) {
    std::fprintf(stderr, "semvs demo: %s\n", s.message().c_str());
    return 1;
  }
  DemoRun run;
  if (int rc = RunRequests(l, a, scn, &run); rc != 0) return rc;
  const double wall = std::chrono::duration<double>(dds::Clock::now() - t0).count();
  l.StopAll();
  const DemoSummary s = Summarize(a, run, *plan, lo, out_abs, wall);
  if (a.json) PrintJson(a, s, run, *plan, security_dir);
  else PrintText(a, s, run, *plan, scn, security_dir);
  return s.converged ? 0 : 1;
}

SEMVS_CLI_COMMAND("demo", "the main job: simulated hybrid 6-DoF positioning with its report", RunDemo);

}  // namespace
}  // namespace semvs::supervisor
