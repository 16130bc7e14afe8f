// `semvs bench stage`: figures of the stage, core and service.
//
// Core (in process, single thread): cost of Advance (one 1 ms step while
// cruising / on a line), of Validate (move, velocity), of PlanLine; and the
// durations of representative moves at the default limits (thesis §5.2.2's
// initial offset: 500 um x, 1 mm y, 2 mm z, 0.1 deg rx, 2 deg rz).
//
// Service (real processes, private domain, loopback, sim in `realtime` mode):
//  - command round trip: StageCommand (velocity) -> ACCEPTED reply;
//  - stop topic -> first state sample at rest (zero velocity, not moving);
//  - commander killed (SIGKILL) while renewing a velocity command every 50 ms
//    -> first state at rest, with a 0.3 s timeout (the watchdog stops it) and
//    with the longest 5 s timeout (only the liveliness watch can stop it sooner).
// Latencies are measured by this process's steady clock from the action to the
// reception of the state sample, so they include one state publication (the
// service publishes at once on a stop, then every 10 ms).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <thread>

#include "semvs/cli/command.h"
#include "semvs/common/process.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/health.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/stage/backend.h"

namespace semvs::stage {
namespace {

using namespace std::chrono_literals;
using SteadyClock = std::chrono::steady_clock;
using StageClient = dds::Client<msg::StageCommand, msg::StageReply>;

double Ms(SteadyClock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

nlohmann::json Summary(std::vector<double> v) {
  nlohmann::json j;
  j["n"] = v.size();
  if (v.empty()) return j;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))]; };
  j["min"] = v.front();
  j["p50"] = q(0.5);
  j["p95"] = q(0.95);
  j["max"] = v.back();
  return j;
}

// Mean wall time of fn over n calls, in ns.
double TimeNs(int n, const std::function<void()>& fn) {
  const auto t0 = SteadyClock::now();
  for (int i = 0; i < n; ++i) fn();
  return std::chrono::duration<double, std::nano>(SteadyClock::now() - t0).count() / n;
}

nlohmann::json CoreFigures(bool smoke) {
  const StageOptions o;
  const int n = smoke ? 20000 : 1000000;
  nlohmann::json j;
  MotionState cruise = Apply(Command::Velocity(1, (Twist6() << 100, -50, 10, 0, 0, 0.01).finished(), 5.0),
                             InitialState(o), o).state;
  cruise = Advance(cruise, 0.1, o).state;
  volatile double sink = 0;
  j["advance_cruise_ns_per_1ms_step"] = TimeNs(n, [&] { sink = sink + Advance(cruise, 1e-3, o).state.q[0]; });
  MotionState line = Apply(Command::MoveAbsolute(2, {3000, -2000, 1000, 0.05, -0.05, 0.2}), InitialState(o), o).state;
  line = Advance(line, 0.5, o).state;
  j["advance_line_ns_per_1ms_step"] = TimeNs(n, [&] { sink = sink + Advance(line, 1e-3, o).state.q[0]; });
  const Command move = Command::MoveAbsolute(3, {100, 200, 300, 0.01, 0.02, 0.03});
  const Command vel = Command::Velocity(4, (Twist6() << 100, -50, 10, 0.001, 0, 0.01).finished(), 0.1);
  j["validate_move_ns"] = TimeNs(n, [&] { sink = sink + Validate(move, cruise, o).ok(); });
  j["validate_velocity_ns"] = TimeNs(n, [&] { sink = sink + Validate(vel, cruise, o).ok(); });
  const Coords goal = ToCoords({3000, -2000, 1000, 0.05, -0.05, 0.2});
  j["plan_line_ns"] = TimeNs(n, [&] { sink = sink + PlanLine(Coords::Zero(), goal, o.limits).duration_s; });

  auto duration = [&](const Pose6& p) { return PlanLine(Coords::Zero(), ToCoords(p), o.limits).duration_s; };
  j["move_duration_s"] = {
      {"thesis_5_2_2_start_offset", duration({500, 1000, 2000, 0.1 * kDegToRad, 0, 2 * kDegToRad})},
      {"full_x_travel_12mm", duration({12000, 0, 0, 0, 0, 0})},
      {"step_1um", duration({1, 0, 0, 0, 0, 0})},
      {"tilt_0_1deg", duration({0, 0, 0, 0.1 * kDegToRad, 0, 0})},
  };
  j["settle_time_s"] = o.settle_time_s;
  return j;
}

struct ServiceRig {
  uint32_t domain;
  std::string log_dir;
  std::unique_ptr<Process> stage;
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<dds::HealthMonitor> health;
  std::unique_ptr<StageClient> client;
  std::unique_ptr<dds::Reader<msg::StageState>> state;
  std::unique_ptr<dds::Writer<msg::StageStop>> stop;

  // Waits for a state sample satisfying pred; returns its reception time.
  std::optional<SteadyClock::time_point> WaitState(const std::function<bool(const msg::StageState&)>& pred,
                                                   std::chrono::milliseconds timeout) {
    const auto deadline = SteadyClock::now() + timeout;
    msg::StageState s;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - SteadyClock::now());
      if (left.count() <= 0 || !state->WaitTake(&s, left)) return std::nullopt;
      if (pred(s)) return SteadyClock::now();
    }
  }
};

bool AtRest(const msg::StageState& s) {
  return dds::FromMsg(s.velocity()).isZero(0.0) && s.motion() != msg::MOTION_MOVING;
}

msg::StageCommand VelocityX(double vx, double timeout_s) {
  msg::StageCommand c;
  c.kind(msg::STAGE_VELOCITY);
  Twist6 t = Twist6::Zero();
  t[0] = vx;
  c.twist(dds::ToMsgTwist(t));
  c.timeout_s(timeout_s);
  return c;
}

// Kills a renewing commander and returns ms from the kill to a state at rest (-1: failed).
double KillOnce(ServiceRig& rig, double vx, double timeout_s, int index) {
  char t[32], v[32];
  std::snprintf(t, sizeof t, "%g", timeout_s);
  std::snprintf(v, sizeof v, "%g", vx);
  Process commander("commander", cli::BinaryDir() + "/semvs",
                    {"bench", "stage-peer", "--domain", std::to_string(rig.domain), "--vx", v, "--timeout-s", t},
                    {}, rig.log_dir + "/commander-" + std::to_string(index) + ".log");
  if (!rig.WaitState([&](const msg::StageState& s) { return std::abs(dds::FromMsg(s.velocity())[0] - vx) < 1e-6; },
                     20s)) {
    std::fprintf(stderr, "bench stage: commander did not get the stage moving:\n%s\n", commander.Log().c_str());
    return -1;
  }
  const auto t0 = SteadyClock::now();
  commander.Kill();
  const auto t1 = rig.WaitState(AtRest, 20s);
  return t1 ? Ms(*t1 - t0) : -1;
}

nlohmann::json ServiceFigures(bool smoke, uint32_t domain, const std::string& stage_log_level) {
  ServiceRig rig;
  rig.domain = domain;
  rig.log_dir = (std::filesystem::temp_directory_path() / ("semvs-bench-stage-" + std::to_string(getpid()))).string();
  std::filesystem::create_directories(rig.log_dir);
  rig.stage = std::make_unique<Process>(
      "stage", cli::BinaryDir() + "/semvs-stage",
      std::vector<std::string>{"--domain", std::to_string(domain), "--set", "sim.time_mode=realtime",
                               "--log-level", stage_log_level},
      std::map<std::string, std::string>{}, rig.log_dir + "/stage.log");
  dds::ParticipantOptions po;
  po.domain_id = domain;
  po.name = "semvs-bench-stage";
  rig.participant = std::make_unique<dds::Participant>(po);
  rig.health = std::make_unique<dds::HealthMonitor>(*rig.participant);
  nlohmann::json j;
  j["time_mode"] = "realtime";
  j["logs"] = rig.log_dir;
  if (!rig.health->WaitHealthy("stage", 30s)) {
    j["error"] = "semvs-stage did not become healthy: " + rig.stage->Log();
    return j;
  }
  rig.client = std::make_unique<StageClient>(*rig.participant, dds::topics::kStageCommand);
  rig.state = rig.participant->MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  rig.stop = rig.participant->MakeWriter<msg::StageStop>(dds::topics::kStageStop, dds::qos::kCommand);
  rig.client->WaitForServer(20s);
  rig.stop->WaitForMatch(1, 20s);

  // 1. Command round trip (velocity renewals, as a servo loop sends them).
  std::vector<double> rtt;
  const int n_rtt = smoke ? 30 : 500;
  for (int i = 0; i < n_rtt; ++i) {
    const auto t0 = SteadyClock::now();
    auto r = rig.client->Call(VelocityX(i % 2 ? 20 : -20, 0.2), 5s);
    if (r.ok()) rtt.push_back(Ms(SteadyClock::now() - t0));
  }
  j["command_round_trip_ms"] = Summary(rtt);
  rig.WaitState(AtRest, 5s);

  // 2. Stop topic -> at rest.
  std::vector<double> stop_ms;
  for (int i = 0; i < (smoke ? 3 : 20); ++i) {
    const double vx = i % 2 ? 300 : -300;
    if (!rig.client->Call(VelocityX(vx, 5.0), 5s).ok()) continue;
    if (!rig.WaitState([&](const msg::StageState& s) { return std::abs(dds::FromMsg(s.velocity())[0] - vx) < 1e-6; },
                       5s))
      continue;
    msg::StageStop m;
    m.reason("bench");
    const auto t0 = SteadyClock::now();
    rig.stop->Write(m);
    if (const auto t1 = rig.WaitState(AtRest, 5s)) stop_ms.push_back(Ms(*t1 - t0));
  }
  j["stop_topic_to_rest_ms"] = Summary(stop_ms);

  // 3. Commander killed.
  for (double timeout_s : {0.3, 5.0}) {
    std::vector<double> kill_ms;
    for (int i = 0; i < (smoke ? 1 : 5); ++i) {
      const double ms = KillOnce(rig, i % 2 ? -150 : 150, timeout_s, static_cast<int>(kill_ms.size() * 10 + i));
      if (ms >= 0) kill_ms.push_back(ms);
    }
    nlohmann::json k = Summary(kill_ms);
    k["timeout_s"] = timeout_s;
    j[timeout_s < 1 ? "commander_killed_to_rest_ms_timeout_0_3s" : "commander_killed_to_rest_ms_timeout_5s"] = k;
  }
  rig.state.reset();
  rig.stop.reset();
  rig.client.reset();
  j["stage_exit_code"] = rig.stage->Stop();
  return j;
}

int RunBench(int argc, char** argv) {
  CLI::App app{"stage figures: core costs, move durations, service latencies (see docs/stage.md)"};
  bool smoke = false, json = false, core_only = false;
  uint32_t domain = 215 + static_cast<uint32_t>(getpid()) % 15;
  app.add_flag("--smoke", smoke, "a run of a few seconds");
  app.add_flag("--json", json, "print JSON only");
  app.add_flag("--core-only", core_only, "skip the service measurements (no processes)");
  app.add_option("--domain", domain, "private DDS domain for the service part")->check(CLI::Range(0, 232));
  std::string stage_log_level = "info";
  app.add_option("--stage-log-level", stage_log_level, "log level of the semvs-stage it starts");
  CLI11_PARSE(app, argc, argv);

  nlohmann::json out;
  out["benchmark"] = "stage";
  out["smoke"] = smoke;
  out["machine"] = {{"hardware_concurrency", std::thread::hardware_concurrency()}};
  out["core"] = CoreFigures(smoke);
  if (!core_only) out["service"] = ServiceFigures(smoke, domain, stage_log_level);
  std::printf("%s\n", out.dump(json ? -1 : 2).c_str());
  return out.contains("service") && out["service"].contains("error") ? 1 : 0;
}

// A commander that writes its velocity requests straight on the request topic
// with a `requester` field naming someone else, renewing every period_ms.
int RunLyingPeer(dds::Participant& p, msg::StageCommand req, const std::string& claimed, int period_ms) {
  auto writer = p.MakeWriter<msg::StageCommand>(dds::RequestTopic(dds::topics::kStageCommand), dds::qos::kCommand);
  if (!writer->WaitForMatch(1, 20s)) {
    std::fprintf(stderr, "stage-peer: no stage on %s\n", dds::RequestTopic(dds::topics::kStageCommand).c_str());
    return 1;
  }
  req.id().requester(claimed);
  std::printf("renewing as '%s'\n", claimed.c_str());
  std::fflush(stdout);
  uint64_t id = 0;
  for (auto next = SteadyClock::now();;) {
    req.id().request_id(++id);
    writer->Write(req);
    next += std::chrono::milliseconds(period_ms);
    std::this_thread::sleep_until(next);  // the loop's period, not a synchronisation
  }
}

// Internal: a stand-in for a servo loop, renewing a velocity command every
// --period-ms until killed (the benchmark and the service tests kill it).
int RunPeer(int argc, char** argv) {
  CLI::App app{"(internal) velocity commander for the stage benchmark and tests"};
  double vx_um_s = 100, timeout_s = 0.3;
  int period_ms = 50;
  uint32_t domain = dds::DefaultDomainId();
  app.add_option("--vx", vx_um_s, "x velocity, um/s");
  app.add_option("--timeout-s", timeout_s, "watchdog timeout of each command");
  app.add_option("--period-ms", period_ms, "renewal period")->check(CLI::Range(1, 10000));
  app.add_option("--domain", domain, "DDS domain");
  std::string spoof;
  app.add_option("--spoof-requester", spoof,
                 "write requests whose requester field claims this identity (a lying client: tests that the "
                 "stage goes by the writer's DDS identity); replies are not awaited");
  CLI11_PARSE(app, argc, argv);
  dds::ParticipantOptions o;
  o.domain_id = domain;
  o.name = "semvs-stage-commander";
  dds::Participant p(o);
  const msg::StageCommand req = VelocityX(vx_um_s, timeout_s);
  if (!spoof.empty()) return RunLyingPeer(p, req, spoof, period_ms);
  StageClient client(p, dds::topics::kStageCommand);
  bool announced = false;
  for (auto next = SteadyClock::now();;) {
    const auto reply = client.Call(req, 2s);
    if (!reply.ok()) {
      // A servo loop carries on: a lost reply (e.g. sent before the stage had
      // matched this reader) or a refusal is reported and the next period retries.
      std::fprintf(stderr, "stage-peer: %s\n", reply.status().ToString().c_str());
      next = SteadyClock::now();
      continue;
    }
    if (!announced) {
      std::printf("renewing\n");
      std::fflush(stdout);
      announced = true;
    }
    next += std::chrono::milliseconds(period_ms);
    std::this_thread::sleep_until(next);  // the loop's period (what a servo does), not a synchronisation
  }
}

}  // namespace
}  // namespace semvs::stage

SEMVS_CLI_COMMAND("bench stage", "stage core costs, move durations, command/stop/watchdog latencies",
                  semvs::stage::RunBench);
SEMVS_CLI_COMMAND("bench stage-peer", "(internal) velocity commander of the stage benchmark and tests",
                  semvs::stage::RunPeer);
