// `semvs bench transport`: frame latency and loss between two processes, over
// SHM and over UDP loopback, at 30 Hz, for 512x512, 1024x768 and 2048x2048
// mono8; with Cyclone DDS's ddsperf on the same payload sizes beside it.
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

int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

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
    for (int i = 0; i < count; ++i) {
      std::this_thread::sleep_until(next);  // the 30 Hz frame clock, not a synchronisation
      next += period;
      m.header().seq(static_cast<uint64_t>(i));
      const int64_t ns = MonotonicNs();
      m.header().stamp().sec(static_cast<int32_t>(ns / 1000000000));
      m.header().stamp().nanosec(static_cast<uint32_t>(ns % 1000000000));
      if (w->Write(m)) ++sent;
    }
    w->WaitForAcknowledgments(5s);
    out["sent"] = sent;
  } else {
    auto r = p.MakeReader<msg::Frame>(kTopic, dds::qos::kImageReliable);
    std::printf("{\"ready\":true}\n");
    std::fflush(stdout);
    std::vector<double> lat_us;
    msg::Frame m;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(
                                                                 static_cast<int64_t>(count * 1000 / rate_hz) + 25000);
    int received = 0;
    while (received < count && std::chrono::steady_clock::now() < deadline) {
      if (!r->WaitTake(&m, 3000ms)) {
        if (received > 0) break;  // publisher done, the rest was lost
        continue;
      }
      const int64_t stamp = static_cast<int64_t>(m.header().stamp().sec()) * 1000000000 + m.header().stamp().nanosec();
      ++received;
      // The first frames pay for first-time allocations along the path: warm-up.
      if (m.header().seq() >= kWarmupFrames) lat_us.push_back(static_cast<double>(MonotonicNs() - stamp) / 1e3);
    }
    out["received"] = received;
    out["p50_us"] = Percentile(lat_us, 0.5);
    out["p99_us"] = Percentile(lat_us, 0.99);
    out["max_us"] = lat_us.empty() ? 0.0 : *std::max_element(lat_us.begin(), lat_us.end());
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

nlohmann::json LastJsonLine(const std::string& log) {
  nlohmann::json j;
  size_t pos = 0;
  while (pos < log.size()) {
    const size_t end = log.find('\n', pos);
    const std::string line = log.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    if (!line.empty() && line[0] == '{') {
      auto parsed = nlohmann::json::parse(line, nullptr, false);
      if (!parsed.is_discarded() && !parsed.contains("ready")) j = parsed;
    }
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  return j;
}

std::string ReadFile(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "r");
  if (!f) return "";
  std::string s;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}

struct Size {
  int w, h;
};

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
  // Lines: "... size N mean Xus min Xus 50% Xus 90% Xus 99% Xus max Xus cnt N"
  const std::regex re(R"(size (\d+) mean ([\d.]+)us min ([\d.]+)us 50% ([\d.]+)us 90% ([\d.]+)us 99% ([\d.]+)us max ([\d.]+)us cnt (\d+))");
  std::vector<double> p50, p99, mx;
  int cnt = 0;
  const std::string log = ReadFile(ping.log_path());
  bool first = true;
  for (auto it = std::sregex_iterator(log.begin(), log.end(), re); it != std::sregex_iterator(); ++it) {
    if (first) {  // the first second includes discovery and warm-up
      first = false;
      continue;
    }
    p50.push_back(std::stod((*it)[4]));
    p99.push_back(std::stod((*it)[6]));
    mx.push_back(std::stod((*it)[7]));
    cnt += std::stoi((*it)[8]);
  }
  if (p50.empty()) return {};
  nlohmann::json j;
  j["size"] = std::to_string(s.w) + "x" + std::to_string(s.h);
  j["transport"] = "udp";
  j["implementation"] = "cyclonedds-0.10 ddsperf";
  j["rtt_p50_us"] = Percentile(p50, 0.5);
  j["rtt_p99_us"] = *std::max_element(p99.begin(), p99.end());
  j["p50_us"] = Percentile(p50, 0.5) / 2;
  j["p99_us"] = *std::max_element(p99.begin(), p99.end()) / 2;
  j["max_us"] = *std::max_element(mx.begin(), mx.end()) / 2;
  j["sent"] = cnt;
  j["received"] = cnt;
  j["note"] = "one-way = round trip / 2; per-second p99, worst second";
  return j;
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
  CLI11_PARSE(app, argc, argv);
  if (smoke) seconds = 1;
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
      nlohmann::json r;
      r["size"] = std::to_string(s.w) + "x" + std::to_string(s.h);
      r["transport"] = transport;
      r["secure"] = v.secure;
      const auto pj = LastJsonLine(ReadFile(pub.log_path()));
      const auto sj = LastJsonLine(ReadFile(sub.log_path()));
      r["sent"] = pj.value("sent", 0);
      r["received"] = sj.value("received", 0);
      r["p50_us"] = sj.value("p50_us", 0.0);
      r["p99_us"] = sj.value("p99_us", 0.0);
      r["max_us"] = sj.value("max_us", 0.0);
      r["throughput_MBps"] = static_cast<double>(r["received"].get<int>()) * s.w * s.h / seconds / 1e6;
      if (!json)
        std::printf("%-10s %-4s%s sent %4d received %4d  p50 %8.0f us  p99 %8.0f us  max %8.0f us  %.1f MB/s\n",
                    r["size"].get<std::string>().c_str(), transport.c_str(), v.secure ? " sec" : "", r["sent"].get<int>(),
                    r["received"].get<int>(), r["p50_us"].get<double>(), r["p99_us"].get<double>(),
                    r["max_us"].get<double>(), r["throughput_MBps"].get<double>());
      out["results"].push_back(r);
    }
    if (!no_ddsperf) {
      auto d = RunDdsperf(s, seconds + 1, domain + 1, dir);
      if (!d.is_null()) {
        if (!json)
          std::printf("%-10s %-4s ddsperf (Cyclone)       p50 %8.0f us  p99 %8.0f us  (round trip / 2)\n",
                      d["size"].get<std::string>().c_str(), "udp", d["p50_us"].get<double>(), d["p99_us"].get<double>());
        out["ddsperf"].push_back(d);
      }
    }
  }
  if (json) std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

SEMVS_CLI_COMMAND("bench transport", "frame latency/loss over SHM and UDP loopback at 30 Hz (+ ddsperf)", RunBench);
SEMVS_CLI_COMMAND("bench transport-peer", "(internal) one end of the transport benchmark", RunPeer);

}  // namespace
}  // namespace semvs::cli
