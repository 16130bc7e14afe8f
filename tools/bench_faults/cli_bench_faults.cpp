// `semvs bench faults` and `semvs bench soak` (issue 19 item 7,
// docs/reliability.md). Both run the pipeline as real processes; both re-run
// themselves inside a private network namespace (`unshare -n`, loopback
// only) when started on a namespace with other interfaces, so the partition
// rig's veth link and every socket stay off the host's network.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "faults.h"
#include "semvs/cli/command.h"
#include "semvs/dds/signals.h"
#include "soak.h"

#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>

namespace semvs::bench_faults {
namespace {

constexpr char kInNetnsEnv[] = "SEMVS_BENCH_FAULTS_NETNS";

// Re-runs this command under `unshare -n` with lo up (once); returns only
// when that is not needed or not possible (then the caller goes on here).
void EnsurePrivateNetns(int argc, char** argv) {
  if (OnlyLoopbackHere() || std::getenv(kInNetnsEnv)) return;
  if (access("/usr/bin/unshare", X_OK) != 0) return;
  setenv(kInNetnsEnv, "1", 1);
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::vector<std::string> args{"/usr/bin/unshare", "-n", "--", "/bin/sh", "-c", "ip link set lo up && exec \"$@\"", "sh",
                                self};
  for (int i = 0; i < argc; ++i) {
    // argv[0] is the command's full name ("semvs bench faults"): its words after "semvs".
    if (i == 0) {
      const std::string full = argv[0];
      args.push_back("bench");
      args.push_back(full.substr(full.rfind(' ') + 1));
    } else {
      args.push_back(argv[i]);
    }
  }
  std::vector<char*> cargs;
  for (auto& a : args) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  execv(cargs[0], cargs.data());  // returns only on failure: run here then
  std::fprintf(stderr, "[bench] cannot re-run under unshare -n; running in this namespace\n");
}

std::string LoadAverage() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

nlohmann::json MachineJson() {
  return {{"hardware_threads", std::thread::hardware_concurrency()}, {"loadavg_at_start", LoadAverage()}};
}

// --json: stdout carries the JSON only; Fast DDS's own log goes to stderr.
void LogToStderr() {
  eprosima::fastdds::dds::Log::ClearConsumers();
  eprosima::fastdds::dds::Log::RegisterConsumer(std::make_unique<eprosima::fastdds::dds::StdoutErrConsumer>());
}

struct FaultsArgs {
  bool json = false, smoke = false;
  std::vector<std::string> services, faults, modes;
  std::string out, frame_transport = "auto";
  FaultRowOptions row;
};

struct Row {
  std::string service;
  Fault fault;
  bool continuous;
};

Result<std::vector<Row>> PlanRows(const FaultsArgs& a) {
  if (a.smoke)
    return std::vector<Row>{{"servo", Fault::kKill, false}, {"dfd", Fault::kHang, true},
                            {"imaging", Fault::kPartition, false}};
  std::vector<Row> rows;
  for (const auto& s : a.services) {
    bool known = false;
    for (const auto& k : PipelineServices()) known = known || k == s;
    if (!known) return InvalidInput("--services: unknown service '" + s + "'");
  }
  for (const auto& f : a.faults) {
    auto fault = ParseFault(f);
    if (!fault.ok()) return fault.status();
    for (const auto& s : a.services)
      for (const auto& m : a.modes) {
        if (m != "step" && m != "continuous") return InvalidInput("--modes: step or continuous, not '" + m + "'");
        rows.push_back({s, *fault, m == "continuous"});
      }
  }
  return rows;
}

struct Bench {
  FaultsArgs a;
  std::string dir, bin_dir;
  nlohmann::json results = nlohmann::json::array();

  void Progress(const char* fmt, const std::string& s) const {
    std::fprintf(stderr, fmt, s.c_str());
  }
  // A row that could not be measured, and why.
  void NotMeasured(const Row& r, const std::string& why) {
    FaultRow row;
    row.service = r.service;
    row.fault = r.fault;
    row.mode = r.continuous ? "continuous" : "step";
    row.why_not = why;
    results.push_back(row.Json());
    Progress("[bench faults] not measured: %s\n", why);
  }
  std::unique_ptr<Rig> MakeRig(const std::string& far, NetnsLink* link, std::string* why) {
    RigOptions ro;
    ro.run_dir = dir + "/" + (far.empty() ? "rig" : "partition-" + far) + "-" + std::to_string(results.size());
    ro.bin_dir = bin_dir;
    ro.frame_transport = a.frame_transport;
    if (link) ro.profile = kNetnsNearProfile, ro.far_profile = kNetnsFarProfile, ro.frame_transport = "copy", ro.far_service = far, ro.link = link;
    auto rig = std::make_unique<Rig>(ro);
    Progress("[bench faults] starting the pipeline in %s\n", ro.run_dir);
    Status s = rig->Start();
    if (s.ok()) s = rig->Teach(std::chrono::seconds(300));
    if (!s.ok()) {
      *why = "rig: " + s.message();
      return nullptr;
    }
    return rig;
  }
  void RunRows(const std::vector<Row>& rows, const std::string& far, NetnsLink* link) {
    std::unique_ptr<Rig> rig;
    for (const Row& r : rows) {
      std::string why;
      if (!rig && !(rig = MakeRig(far, link, &why))) {
        NotMeasured(r, why);
        continue;
      }
      Progress("[bench faults] %s\n", r.service + " " + ToString(r.fault) + " " + (r.continuous ? "continuous" : "step"));
      FaultRow row = RunFaultRow(*rig, r.service, r.fault, r.continuous, a.row, link);
      results.push_back(row.Json());
      Progress("[bench faults]   %s\n", results.back().dump());
      if (!row.recovered) rig.reset();  // the next row on a fresh pipeline
      if (dds::TerminationRequested()) return;
    }
  }
};

nlohmann::json Summary(const nlohmann::json& results) {
  int measured = 0, named = 0, recovered = 0, fast = 0, halted = 0;
  double worst_detect = 0, worst_halt = 0;
  for (const auto& r : results) {
    if (!r["measured"].get<bool>()) continue;
    ++measured;
    named += r["named"].get<bool>();
    recovered += r["recovered"].get<bool>();
    if (r["detected_s"].is_number()) {
      worst_detect = std::max(worst_detect, r["detected_s"].get<double>());
      fast += r["detected_s"].get<double>() <= 1.5;
    }
    if (r["stage_halted_s"].is_number()) {
      worst_halt = std::max(worst_halt, r["stage_halted_s"].get<double>());
      halted += r["stage_halted_s"].get<double>() <= 0.25;
    }
  }
  return {{"rows", results.size()}, {"measured", measured}, {"named", named}, {"recovered", recovered},
          {"detected_within_1_5_s", fast}, {"halted_within_0_25_s", halted},
          {"worst_detected_s", worst_detect}, {"worst_stage_halted_s", worst_halt}};
}

void AddFaultsOptions(CLI::App& app, FaultsArgs& a) {
  a.services = PipelineServices();
  a.faults = {"kill", "hang", "partition"};
  a.modes = {"step", "continuous"};
  app.add_flag("--json", a.json, "print the results as JSON on stdout (progress stays on stderr)");
  app.add_flag("--smoke", a.smoke, "one row of each fault: servo kill (step), dfd hang (continuous), imaging partition (step)");
  app.add_option("--services", a.services, "services to fault")->delimiter(',')->capture_default_str();
  app.add_option("--faults", a.faults, "kill, hang, partition")->delimiter(',')->capture_default_str();
  app.add_option("--modes", a.modes, "step, continuous")->delimiter(',')->capture_default_str();
  app.add_option("--hang-s", a.row.hang_s, "SIGSTOP → SIGCONT after this long")->capture_default_str();
  app.add_option("--partition-s", a.row.partition_s, "link down → up after this long")->capture_default_str();
  app.add_option("--out", a.out, "folder for logs and run reports (default /tmp/semvs-bench-faults-<pid>)");
  app.add_option("--frame-transport", a.frame_transport, "the services' frames: auto (as semvs up), copy, zero-copy "
                 "(the partition rig always copies)")->capture_default_str()->check(CLI::IsMember({"auto", "copy", "zero-copy"}));
}

// The QoS library with the partition rig's profile, for this process and its children.
bool UseNetnsQos(const std::string& dir, std::string* why) {
  NetnsLink addresses("probe", dir);  // not made: only its addresses
  const std::string path = dir + "/semvs_qos_bench.xml";
  if (!WriteNetnsQosFile(dds::QosFilePath(), path, addresses.near_ip(), addresses.far_ip(), why)) return false;
  setenv("SEMVS_QOS_FILE", path.c_str(), 1);
  return true;
}

int RunFaultsBench(int argc, char** argv) {
  CLI::App app{"faults (kill, hang 5 s, network partition) of every service mid-run: detection, stage halt, "
               "naming, recovery", "semvs bench faults"};
  Bench b;
  AddFaultsOptions(app, b.a);
  CLI11_PARSE(app, argc, argv);
  std::string why;
  if (!b.a.row.IsValid(&why)) return std::fprintf(stderr, "semvs bench faults: %s\n", why.c_str()), 2;
  auto rows = PlanRows(b.a);
  if (!rows.ok()) return std::fprintf(stderr, "semvs bench faults: %s\n", rows.status().message().c_str()), 2;
  EnsurePrivateNetns(argc, argv);
  LogToStderr();
  dds::InstallTerminationHandlers();
  b.dir = b.a.out.empty() ? "/tmp/semvs-bench-faults-" + std::to_string(getpid()) : std::filesystem::absolute(b.a.out).string();
  b.bin_dir = cli::BinaryDir();
  std::filesystem::create_directories(b.dir);
  const bool qos = UseNetnsQos(b.dir, &why);
  nlohmann::json out{{"bench", "faults"}, {"machine", MachineJson()}, {"log_dir", b.dir},
                     {"hang_s", b.a.row.hang_s}, {"partition_s", b.a.row.partition_s}};
  std::vector<Row> plain, part;
  for (const Row& r : *rows) (r.fault == Fault::kPartition ? part : plain).push_back(r);
  b.RunRows(plain, "", nullptr);
  for (const auto& s : PipelineServices()) {
    std::vector<Row> mine;
    for (const Row& r : part)
      if (r.service == s) mine.push_back(r);
    if (mine.empty() || dds::TerminationRequested()) continue;
    NetnsLink link(s, b.dir);
    std::string no;
    if (!qos || !link.Make(&no)) {
      for (const Row& r : mine) b.NotMeasured(r, "partition rig: " + (qos ? no : why));
      continue;
    }
    b.RunRows(mine, s, &link);
  }
  out["results"] = b.results;
  out["summary"] = Summary(b.results);
  out["machine"]["loadavg_at_end"] = LoadAverage();
  if (b.a.json) std::printf("%s\n", out.dump(2).c_str());
  else std::printf("%s\n", out["summary"].dump(2).c_str());
  return 0;
}

SEMVS_CLI_COMMAND("bench faults", "kill / hang / partition every service mid-run: detection, halt, naming, recovery",
                  RunFaultsBench);

int RunSoakBench(int argc, char** argv) {
  CLI::App app{"repeated positioning runs on the pipeline as processes: failures and per-service growth of RSS, "
               "file descriptors, threads and /dev/shm files (from /proc)", "semvs bench soak"};
  SoakOptions o;
  bool json = false, smoke = false;
  std::string out_dir, frame_transport = "auto";
  app.add_option("--frame-transport", frame_transport, "the services' frames: auto (as semvs up), copy, zero-copy")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "copy", "zero-copy"}));
  app.add_option("--minutes", o.minutes, "how long to run")->capture_default_str();
  app.add_option("--max-runs", o.max_runs, "stop after this many runs (0: the time decides)")->capture_default_str();
  app.add_option("--warmup-runs", o.warmup_runs, "runs before the baseline sample")->capture_default_str();
  app.add_flag("--json", json, "print the results as JSON on stdout");
  app.add_flag("--smoke", smoke, "three runs (one warm-up), at most 5 minutes");
  app.add_option("--out", out_dir, "folder for logs and run reports (default /tmp/semvs-bench-soak-<pid>)");
  CLI11_PARSE(app, argc, argv);
  if (smoke) o.minutes = 5, o.max_runs = 3, o.warmup_runs = 1;
  std::string why;
  if (!o.IsValid(&why)) return std::fprintf(stderr, "semvs bench soak: %s\n", why.c_str()), 2;
  EnsurePrivateNetns(argc, argv);
  LogToStderr();
  dds::InstallTerminationHandlers();
  RigOptions ro;
  ro.run_dir = out_dir.empty() ? "/tmp/semvs-bench-soak-" + std::to_string(getpid()) : std::filesystem::absolute(out_dir).string();
  ro.bin_dir = cli::BinaryDir();
  ro.frame_transport = frame_transport;
  Rig rig(ro);
  const std::string load0 = LoadAverage();
  Status s = rig.Start();
  if (s.ok()) s = rig.Teach(std::chrono::seconds(300));
  if (!s.ok()) return std::fprintf(stderr, "semvs bench soak: %s\n", s.message().c_str()), 1;
  nlohmann::json out = RunSoak(rig, o, true);
  out["bench"] = "soak";
  out["machine"] = {{"hardware_threads", std::thread::hardware_concurrency()}, {"loadavg_at_start", load0},
                    {"loadavg_at_end", LoadAverage()}};
  out["log_dir"] = ro.run_dir;
  std::printf("%s\n", (json ? out : nlohmann::json{{"runs", out["runs"]}, {"failures", out["failures"]}}).dump(2).c_str());
  return out["failures"].get<int>() == 0 ? 0 : 1;
}

SEMVS_CLI_COMMAND("bench soak", "repeated positioning runs: failures, RSS / fd / thread / shm growth per service",
                  RunSoakBench);

}  // namespace
}  // namespace semvs::bench_faults
