// `semvs bench transport`: frame latency and loss between two processes, over
// SHM and over UDP loopback, at 30 Hz, for 512x512, 1024x768 and 2048x2048
// mono8, and zero-copy (data sharing + loaned plain samples, bench_transport_zc.cpp);
// with Cyclone DDS's ddsperf on the same payload sizes beside it. `--lab`: the
// two-host case in network namespaces (bench_transport_lab.cpp).
//
// Method: the publisher stamps each frame with CLOCK_MONOTONIC (shared by
// processes on one host) at write(); the subscriber takes it in a WaitSet
// loop and records now − stamp. Frames use the "image_reliable" QoS class.
// ddsperf measures round trips (ping/pong); we print half the round trip as
// its one-way figure and keep the round trip beside it.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <regex>
#include <thread>
#include <unistd.h>
#include <filesystem>

#include "bench_transport_secure.h"
#include "bench_transport.h"
#include "semvs/cli/command.h"
#include "semvs/common/process.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/participant.h"
#include "semvs/dds/topics.h"

namespace semvs::cli {
namespace {

using namespace std::chrono_literals;
constexpr char kTopic[] = "rt/semvs/bench/frame";
constexpr uint64_t kWarmupFrames = 3;

using bench::LastJsonLine;
using bench::MonotonicNs;
using bench::Percentile;
using bench::ProcessCpuUs;
using bench::ReadFile;
using bench::Size;

// Hidden: one end of a measurement, started by `semvs bench transport`.
int RunPeer(int argc, char** argv) {
  CLI::App app{"transport benchmark peer (internal)", "semvs bench transport-peer"};
  std::string mode, profile;
  int width = 0, height = 0, count = 0, domain = 0;
  double rate_hz = 30;
  app.add_option("mode", mode)->required();
  app.add_option("--profile", profile)->required();
  app.add_option("--width", width)->required();
  app.add_option("--height", height)->required();
  app.add_option("--count", count)->required();
  app.add_option("--domain", domain)->required();
  app.add_option("--rate-hz", rate_hz);
  CLI11_PARSE(app, argc, argv);
  dds::ParticipantOptions o;
  o.domain_id = static_cast<uint32_t>(domain);
  o.profile = profile;
  o.name = "semvs-bench-" + mode;
  dds::Participant p(o);
  nlohmann::json out;
  if (mode == "pub") {
    auto w = p.MakeWriter<msg::Frame>(kTopic, dds::qos::kImageReliable);
    if (!w->WaitForMatch(1, 20s)) {
      std::fprintf(stderr, "no subscriber\n");
      return 1;
    }
    Frame f;
    f.image = cv::Mat(height, width, CV_8UC1, cv::Scalar(128));
    msg::Frame m = dds::ToMsg(f);
    const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / rate_hz));
    auto next = std::chrono::steady_clock::now();
    int sent = 0;
    double cpu0 = 0;
    for (int i = 0; i < count; ++i) {
      std::this_thread::sleep_until(next);  // the 30 Hz frame clock, not a synchronisation
      next += period;
      if (i == static_cast<int>(kWarmupFrames)) cpu0 = ProcessCpuUs();
      m.header().seq(static_cast<uint64_t>(i));
      const int64_t ns = MonotonicNs();
      m.header().stamp().sec(static_cast<int32_t>(ns / 1000000000));
      m.header().stamp().nanosec(static_cast<uint32_t>(ns % 1000000000));
      if (w->Write(m)) ++sent;
      // The writer matched the reader, but the reader may match the writer
      // later (two hosts: each learns of the other through the discovery
      // server): a frame it dropped meanwhile is repaired only while it is
      // in the writer's history (keep last 4). The first frame is a
      // warm-up: the stream starts once the reader acknowledged it.
      if (i == 0 && !w->WaitForAcknowledgments(20s)) {
        std::fprintf(stderr, "the subscriber did not acknowledge the first frame in 20 s\n");
        return 1;
      }
      if (i == 0) next = std::chrono::steady_clock::now() + period;
    }
    const double cpu_us = ProcessCpuUs() - cpu0;
    w->WaitForAcknowledgments(5s);
    out["sent"] = sent;
    out["cpu_us_per_frame"] = cpu_us / std::max(1, count - static_cast<int>(kWarmupFrames));
  } else {
    auto r = p.MakeReader<msg::Frame>(kTopic, dds::qos::kImageReliable);
    std::printf("{\"ready\":true}\n");
    std::fflush(stdout);
    std::vector<double> lat_us;
    msg::Frame m;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(
                                                                 static_cast<int64_t>(count * 1000 / rate_hz) + 25000);
    int received = 0;
    double cpu0 = 0, cpu1 = 0;
    while (received < count && std::chrono::steady_clock::now() < deadline) {
      if (!r->WaitTake(&m, 3000ms)) {
        if (received > 0) break;  // publisher done, the rest was lost
        continue;
      }
      const int64_t stamp = static_cast<int64_t>(m.header().stamp().sec()) * 1000000000 + m.header().stamp().nanosec();
      ++received;
      // The first frames pay for first-time allocations along the path: warm-up.
      if (m.header().seq() >= kWarmupFrames) lat_us.push_back(static_cast<double>(MonotonicNs() - stamp) / 1e3);
      if (m.header().seq() == kWarmupFrames) cpu0 = ProcessCpuUs();
      cpu1 = ProcessCpuUs();
    }
    out["cpu_us_per_frame"] = lat_us.size() > 1 ? (cpu1 - cpu0) / static_cast<double>(lat_us.size() - 1) : 0.0;
    out["received"] = received;
    out["p50_us"] = Percentile(lat_us, 0.5);
    out["p99_us"] = Percentile(lat_us, 0.99);
    out["max_us"] = lat_us.empty() ? 0.0 : *std::max_element(lat_us.begin(), lat_us.end());
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

// ddsperf ping/pong on loopback; returns {} when ddsperf is not there.
nlohmann::json RunDdsperf(const Size& s, double seconds, int domain, const std::string& dir) {
  const std::string exe = "/usr/bin/ddsperf";
  if (access(exe.c_str(), X_OK) != 0) return {};
  const std::map<std::string, std::string> env{
      {"CYCLONEDDS_URI",
       "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
       "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
       "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>"}};
  const std::string bytes = std::to_string(s.w * s.h);
  const std::string dur = std::to_string(static_cast<int>(seconds + 2));
  Process pong("ddsperf-pong", exe, {"-i", std::to_string(domain), "-D", std::to_string(static_cast<int>(seconds + 4)), "pong"},
               env, dir + "/ddsperf-pong.log");
  Process ping("ddsperf-ping", exe, {"-i", std::to_string(domain), "-D", dur, "ping", "30Hz", "size", bytes}, env,
               dir + "/ddsperf-ping.log");
  ping.Wait(std::chrono::milliseconds(static_cast<int64_t>((seconds + 20) * 1000)));
  pong.Stop(2000ms);
  return bench::ParseDdsperfPing(ReadFile(ping.log_path()), s);
}

std::string LoadAverage() {
  std::string s = ReadFile("/proc/loadavg");
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

// Prints the run (JSON or the load lines) and applies --require-no-loss.
int Finish(nlohmann::json* out, bool json, bool require_no_loss) {
  (*out)["load_avg_end"] = LoadAverage();
  if (json) std::printf("%s\n", out->dump(2).c_str());
  else std::printf("load average (1/5/15 min): start %s, end %s\n", (*out)["load_avg_start"].get<std::string>().c_str(),
                   (*out)["load_avg_end"].get<std::string>().c_str());
  std::string why;
  if (require_no_loss && bench::CheckNoLoss(*out, &why) != 0) {
    std::fprintf(stderr, "frames lost: %s\n", why.c_str());
    return 1;
  }
  return 0;
}

int RunLab(double seconds, bool smoke, bool no_ddsperf, int mtu, const std::vector<std::string>& cases, bool json,
           bool require_no_loss) {
  nlohmann::json out;
  out["machine"] = std::to_string(std::thread::hardware_concurrency()) + " cores";
  out["seconds"] = seconds;
  out["load_avg_start"] = LoadAverage();
  out["results"] = nlohmann::json::array();
  out["ddsperf"] = nlohmann::json::array();
  bench::LabOptions o;
  o.seconds = seconds;
  o.smoke = smoke;
  o.no_ddsperf = no_ddsperf;
  o.mtu = mtu;
  o.cases = cases;
  std::string why;
  const int rc = bench::RunLabBench(o, BinaryDir() + "/semvs", &out, &why);
  if (rc != 0) {
    std::fprintf(stderr, "%s%s\n", rc == 77 ? "SKIPPED: " : "", why.c_str());
    return rc;
  }
  if (!json) {
    for (const auto& r : out["results"]) bench::PrintRow(r);
    for (const auto& d : out["ddsperf"]) bench::PrintDdsperfRow(d);
  }
  return Finish(&out, json, require_no_loss);
}

int RunBench(int argc, char** argv) {
  CLI::App app{"frame transport benchmark: SHM vs UDP loopback, 30 Hz, with ddsperf beside it",
               "semvs bench transport"};
  bool json = false, smoke = false, no_ddsperf = false, secure = false;
  double seconds = 5;
  app.add_flag("--json", json, "print JSON");
  app.add_flag("--smoke", smoke, "a short run (1 s, two sizes) for CI");
  app.add_option("--seconds", seconds, "duration per size and transport")->capture_default_str()->check(CLI::Range(0.5, 600.0));
  app.add_flag("--no-ddsperf", no_ddsperf, "skip the Cyclone DDS peer");
  app.add_flag("--secure", secure, "also with DDS-Security on, same run (results[].secure)");
  bool lab = false, no_zero_copy = false, require_no_loss = false;
  std::vector<std::string> lab_cases;
  app.add_option("--case", lab_cases, "--lab: a frame size and rate WxH@HZ (repeatable; default 512x512@30, "
                                      "1024x768@30, 2048x2048@10)");
  app.add_flag("--lab", lab,
               "the two-host case: two network namespaces joined by a veth pair (made here), a discovery server, "
               "profile semvs_lab, ddsperf over the same link (needs root)");
  int lab_mtu = 1500;
  app.add_option("--mtu", lab_mtu, "--lab: the link's MTU (9000: jumbo frames, as on a camera LAN)")
      ->capture_default_str()
      ->check(CLI::Range(1280, 65535));
  app.add_flag("--no-zero-copy", no_zero_copy, "skip the zero-copy rows (data sharing, loaned samples)");
  app.add_flag("--require-no-loss", require_no_loss, "exit 1 when a row lost or corrupted frames (CI)");
  CLI11_PARSE(app, argc, argv);
  if (smoke) seconds = 1;
  if (lab) return RunLab(seconds, smoke, no_ddsperf, lab_mtu, lab_cases, json, require_no_loss);
  std::vector<Size> sizes{{512, 512}, {1024, 768}, {2048, 2048}};
  if (smoke) sizes = {{512, 512}, {1024, 768}};
  const std::string self = BinaryDir() + "/semvs";
  const std::string dir = "/tmp/semvs-bench-transport-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const int domain = 200 + getpid() % 30;
  const int count = static_cast<int>(seconds * 30);
  nlohmann::json out;
  out["machine"] = std::to_string(std::thread::hardware_concurrency()) + " cores";
  out["rate_hz"] = 30;
  out["seconds"] = seconds;
  out["load_avg_start"] = LoadAverage();
  out["results"] = nlohmann::json::array();
  out["ddsperf"] = nlohmann::json::array();
  const auto variants = TransportVariants(secure, dir);
  for (const auto& s : sizes) {
    for (const auto& v : variants) {
      const std::string& transport = v.transport;
      const std::string& profile = v.profile;
      const std::vector<std::string> common{"--profile", profile, "--width", std::to_string(s.w), "--height",
                                            std::to_string(s.h), "--count", std::to_string(count), "--domain",
                                            std::to_string(domain)};
      std::vector<std::string> sub_args{"bench", "transport-peer", "sub"};
      sub_args.insert(sub_args.end(), common.begin(), common.end());
      std::vector<std::string> pub_args{"bench", "transport-peer", "pub"};
      pub_args.insert(pub_args.end(), common.begin(), common.end());
      const std::string tag = std::to_string(s.w) + "x" + std::to_string(s.h) + "-" + transport + (v.secure ? "-secure" : "");
      Process sub("sub", self, sub_args, v.env, dir + "/" + tag + "-sub.log");
      Process pub("pub", self, pub_args, v.env, dir + "/" + tag + "-pub.log");
      const auto limit = std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000) + 60000);
      pub.Wait(limit);
      sub.Wait(limit);
      nlohmann::json r = bench::MakeRow(s, transport, 30, seconds, LastJsonLine(ReadFile(pub.log_path())),
                                        LastJsonLine(ReadFile(sub.log_path())));
      r["secure"] = v.secure;
      if (!json) bench::PrintRow(r);
      out["results"].push_back(r);
    }
    for (const char* reader : {"reliable", "best-effort"}) {
      if (no_zero_copy) break;
      nlohmann::json r = bench::RunZeroCopyRow(self, s, seconds, 30, domain, dir, reader);
      r["secure"] = false;
      if (!json) bench::PrintRow(r);
      out["results"].push_back(r);
    }
    if (!no_ddsperf) {
      auto d = RunDdsperf(s, seconds + 1, domain + 1, dir);
      if (!d.is_null()) {
        if (!json) bench::PrintDdsperfRow(d);
        out["ddsperf"].push_back(d);
      }
    }
  }
  return Finish(&out, json, require_no_loss);
}

SEMVS_CLI_COMMAND("bench transport", "frame latency/loss over SHM and UDP loopback at 30 Hz (+ ddsperf)", RunBench);
SEMVS_CLI_COMMAND("bench transport-peer", "(internal) one end of the transport benchmark", RunPeer);

}  // namespace
}  // namespace semvs::cli
