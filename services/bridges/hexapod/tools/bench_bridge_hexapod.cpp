// `semvs bench bridge-hexapod`: latencies of semvs-bridge-hexapod against the
// GCS controller emulator (tests/bridges/gcs_emulator.py), real processes on a
// private DDS domain, TCP on 127.0.0.1.
//
//  - command -> MOV: a StageCommand (relative move) written by this process
//    -> the emulator's reception of the MOV line;
//  - stop -> HLT: a StageStop sample during a velocity motion -> the
//    emulator's reception of HLT;
//  - connection loss -> fault: the emulator drops the connection -> the first
//    state sample with MOTION_FAULT received here.
// Both ends time on CLOCK_MONOTONIC (std::chrono::steady_clock here, Python's
// time.monotonic() in the emulator), so the differences are one-way latencies.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <thread>

#include "gcs_emulator_process.h"
#include "semvs/cli/command.h"
#include "semvs/common/process.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/health.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"

namespace semvs::bridges {
namespace {

using namespace std::chrono_literals;
using SteadyClock = std::chrono::steady_clock;
using StageClient = dds::Client<msg::StageCommand, msg::StageReply>;

double NowS() { return std::chrono::duration<double>(SteadyClock::now().time_since_epoch()).count(); }

nlohmann::json Summary(std::vector<double> v) {
  nlohmann::json j;
  j["n"] = v.size();
  if (v.empty()) return j;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))]; };
  j["min"] = v.front();
  j["p50"] = q(0.5);
  j["p99"] = q(0.99);
  j["max"] = v.back();
  return j;
}

// `uptime`'s line (the machine is shared: the load says what the figures are worth).
std::string Uptime() {
  std::string out;
  if (FILE* f = ::popen("uptime", "r")) {
    char buf[256];
    while (std::fgets(buf, sizeof buf, f)) out += buf;
    ::pclose(f);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

struct Rig {
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<StageClient> client;
  std::unique_ptr<dds::Reader<msg::StageState>> state;
  std::unique_ptr<dds::Writer<msg::StageStop>> stop;

  bool WaitState(const std::function<bool(const msg::StageState&)>& pred, std::chrono::milliseconds timeout) {
    const auto deadline = SteadyClock::now() + timeout;
    msg::StageState s;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - SteadyClock::now());
      if (left.count() <= 0 || !state->WaitTake(&s, left)) return false;
      if (pred(s)) return true;
    }
  }
};

// The reception time of the first `prefix` command at or after t0 (nullopt if none within 2 s).
std::optional<double> ReceivedAfter(testing::GcsEmulator& emu, const std::string& prefix, double t0) {
  const double end = NowS() + 2;
  while (NowS() < end) {
    for (double t : emu.SentTimes(prefix))
      if (t >= t0) return t;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // spare the emulator: its timestamp is the figure
  }
  return std::nullopt;
}

msg::StageCommand RelativeX(double dx_um) {
  msg::StageCommand c;
  c.kind(msg::STAGE_MOVE_RELATIVE);
  c.target(dds::ToMsg(Pose6{dx_um, 0, 0, 0, 0, 0}));
  return c;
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

std::vector<double> MoveLatencies(Rig& rig, testing::GcsEmulator& emu, int n) {
  std::vector<double> ms;
  for (int i = 0; i < n; ++i) {
    emu.Clear();
    uint64_t id = 0;
    const double t0 = NowS();
    auto r = rig.client->Call(RelativeX(i % 2 ? -1 : 1), 5s, &id);
    if (!r.ok() || r->phase() != msg::STAGE_REPLY_ACCEPTED) continue;
    if (auto t = ReceivedAfter(emu, "MOV ", t0)) ms.push_back((*t - t0) * 1e3);
    rig.client->WaitReply(id, 5s);  // DONE before the next one
  }
  return ms;
}

std::vector<double> StopLatencies(Rig& rig, testing::GcsEmulator& emu, int n) {
  std::vector<double> ms;
  for (int i = 0; i < n; ++i) {
    const double vx = i % 2 ? 200 : -200;
    if (!rig.client->Call(VelocityX(vx, 2.0), 5s).ok()) continue;
    if (!rig.WaitState([](const msg::StageState& s) { return s.motion() == msg::MOTION_MOVING; }, 5s)) continue;
    emu.Clear();
    msg::StageStop m;
    m.reason("bench");
    const double t0 = NowS();
    rig.stop->Write(m);
    if (auto t = ReceivedAfter(emu, "HLT", t0)) ms.push_back((*t - t0) * 1e3);
    rig.WaitState([](const msg::StageState& s) { return s.motion() == msg::MOTION_SETTLED; }, 5s);
  }
  return ms;
}

std::vector<double> FaultLatencies(Rig& rig, testing::GcsEmulator& emu, int n) {
  std::vector<double> ms;
  for (int i = 0; i < n; ++i) {
    rig.WaitState([](const msg::StageState& s) { return s.motion() == msg::MOTION_SETTLED; }, 5s);
    const double t0 = NowS();
    emu.Control("drop");
    if (rig.WaitState([](const msg::StageState& s) { return s.motion() == msg::MOTION_FAULT; }, 5s))
      ms.push_back((NowS() - t0) * 1e3);
    // Reconnected (the fault says so), then a stop acknowledges it.
    rig.WaitState([](const msg::StageState& s) { return s.fault().find("reconnected") != std::string::npos; }, 5s);
    msg::StageCommand stop;
    stop.kind(msg::STAGE_STOP);
    rig.client->Call(stop, 5s);
  }
  return ms;
}

int Run(int argc, char** argv) {
  CLI::App app{"Latencies of semvs-bridge-hexapod against the GCS controller emulator", "semvs bench bridge-hexapod"};
  bool smoke = false, json = false;
  uint32_t domain = 200 + static_cast<uint32_t>(getpid()) % 15;
  int n = 100;
  app.add_flag("--smoke", smoke, "a run of a few seconds");
  app.add_flag("--json", json, "print JSON only");
  app.add_option("--domain", domain, "private DDS domain")->check(CLI::Range(0, 232));
  app.add_option("--n", n, "trials per latency (stop, MOV); connection loss: n/10")->check(CLI::Range(3, 10000));
  CLI11_PARSE(app, argc, argv);
  if (smoke) n = 10;
  const std::string log_dir =
      (std::filesystem::temp_directory_path() / ("semvs-bench-bridge-hexapod-" + std::to_string(getpid()))).string();
  std::filesystem::create_directories(log_dir);
  nlohmann::json out;
  out["uptime"] = Uptime();
  out["logs"] = log_dir;
  try {
    testing::GcsEmulator emu({}, log_dir);
    Process bridge("stage", cli::BinaryDir() + "/semvs-bridge-hexapod",
                   {"--domain", std::to_string(domain), "--set", "gcs.port=" + std::to_string(emu.port()), "--set",
                    "gcs.poll_hz=100", "--set", "gcs.move_velocity=2", "--set", "gcs.reconnect_interval_s=0.1"},
                   {}, log_dir + "/bridge.log");
    Rig rig;
    dds::ParticipantOptions po;
    po.domain_id = domain;
    po.name = "semvs-bench-bridge-hexapod";
    rig.participant = std::make_unique<dds::Participant>(po);
    dds::HealthMonitor health(*rig.participant);
    if (!health.WaitHealthy("stage", 30s)) throw std::runtime_error("the bridge did not become healthy: " + bridge.Log());
    rig.client = std::make_unique<StageClient>(*rig.participant, dds::topics::kStageCommand);
    rig.state = rig.participant->MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
    rig.stop = rig.participant->MakeWriter<msg::StageStop>(dds::topics::kStageStop, dds::qos::kCommand);
    rig.client->WaitForServer(20s);
    rig.stop->WaitForMatch(1, 20s);
    const nlohmann::json mov = Summary(MoveLatencies(rig, emu, n));
    const nlohmann::json stop = Summary(StopLatencies(rig, emu, n));
    const nlohmann::json fault = Summary(FaultLatencies(rig, emu, std::max(3, n / 10)));
    out["command_to_mov_ms"] = mov;
    out["stop_to_hlt_ms"] = stop;
    out["fault_after_loss"] = fault;
    out["mov_p50_ms"] = mov.value("p50", -1.0);
    out["mov_p99_ms"] = mov.value("p99", -1.0);
    out["stop_p99_ms"] = stop.value("p99", -1.0);
    out["fault_after_loss_ms"] = fault.value("max", -1.0);
    out["stop_p99_ok"] = out["stop_p99_ms"].get<double>() >= 0 && out["stop_p99_ms"].get<double>() <= 20;
    out["fault_after_loss_ok"] =
        out["fault_after_loss_ms"].get<double>() >= 0 && out["fault_after_loss_ms"].get<double>() <= 1000;
    bridge.Stop();
  } catch (const std::exception& e) {
    out["error"] = e.what();
  }
  out["uptime_after"] = Uptime();
  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::printf("bench bridge-hexapod (%s)\n", out["uptime"].get<std::string>().c_str());
    if (out.contains("error")) std::printf("  error: %s\n", out["error"].get<std::string>().c_str());
    for (const char* k : {"mov_p50_ms", "mov_p99_ms", "stop_p99_ms", "fault_after_loss_ms"})
      if (out.contains(k)) std::printf("  %-22s %.2f\n", k, out[k].get<double>());
  }
  return out.contains("error") ? 1 : 0;
}

}  // namespace
}  // namespace semvs::bridges

SEMVS_CLI_COMMAND("bench bridge-hexapod", "hexapod bridge vs the GCS emulator: command->MOV, stop->HLT, loss->fault",
                  semvs::bridges::Run);
