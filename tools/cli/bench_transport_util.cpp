// Shared pieces of `semvs bench transport` (see bench_transport.h).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <regex>

#include "bench_transport.h"
#include "semvs/common/process.h"

namespace semvs::cli::bench {

std::string SizeName(const Size& s) { return std::to_string(s.w) + "x" + std::to_string(s.h); }

int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double ProcessCpuUs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) / 1e3;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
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

nlohmann::json RunPair(const PairSpec& spec, const std::string& dir) {
  const std::vector<std::string> sub_args(spec.sub_cmd.begin() + 1, spec.sub_cmd.end());
  const std::vector<std::string> pub_args(spec.pub_cmd.begin() + 1, spec.pub_cmd.end());
  Process sub("sub", spec.sub_cmd.front(), sub_args, spec.env, dir + "/" + spec.tag + "-sub.log");
  Process pub("pub", spec.pub_cmd.front(), pub_args, spec.env, dir + "/" + spec.tag + "-pub.log");
  const auto limit = std::chrono::milliseconds(static_cast<int64_t>(spec.seconds * 1000) + 60000);
  pub.Wait(limit);
  sub.Wait(limit);
  nlohmann::json j;
  j["pub"] = LastJsonLine(ReadFile(pub.log_path()));
  j["sub"] = LastJsonLine(ReadFile(sub.log_path()));
  return j;
}

nlohmann::json MakeRow(const Size& s, const std::string& transport, double rate_hz, double seconds,
                       const nlohmann::json& pub_result, const nlohmann::json& sub_result) {
  nlohmann::json r;
  // A peer that wrote no result line (crashed, or never matched) counts as
  // nothing sent / received, and the row says which one it was.
  const nlohmann::json pub = pub_result.is_object() ? pub_result : nlohmann::json::object();
  const nlohmann::json sub = sub_result.is_object() ? sub_result : nlohmann::json::object();
  if (!pub_result.is_object() || !sub_result.is_object())
    r["error"] = std::string(!pub_result.is_object() ? "the publisher" : "the subscriber") +
                 " peer wrote no result line (see its log)";
  r["size"] = SizeName(s);
  r["transport"] = transport;
  r["rate_hz"] = rate_hz;
  r["sent"] = pub.value("sent", 0);
  r["received"] = sub.value("received", 0);
  r["p50_us"] = sub.value("p50_us", 0.0);
  r["p99_us"] = sub.value("p99_us", 0.0);
  r["max_us"] = sub.value("max_us", 0.0);
  r["pub_cpu_us_per_frame"] = pub.value("cpu_us_per_frame", 0.0);
  r["sub_cpu_us_per_frame"] = sub.value("cpu_us_per_frame", 0.0);
  if (sub.contains("corrupt")) r["corrupt"] = sub["corrupt"];
  r["throughput_MBps"] = static_cast<double>(r["received"].get<int>()) * s.w * s.h / seconds / 1e6;
  return r;
}

void PrintRow(const nlohmann::json& r) {
  std::printf("%-10s %-9s %4.0f Hz sent %4d received %4d  p50 %8.1f us  p99 %8.1f us  max %8.1f us  "
              "cpu/frame pub %7.1f us sub %7.1f us\n",
              r["size"].get<std::string>().c_str(), r["transport"].get<std::string>().c_str(),
              r["rate_hz"].get<double>(), r["sent"].get<int>(), r["received"].get<int>(), r["p50_us"].get<double>(),
              r["p99_us"].get<double>(), r["max_us"].get<double>(), r["pub_cpu_us_per_frame"].get<double>(),
              r["sub_cpu_us_per_frame"].get<double>());
}

nlohmann::json ParseDdsperfPing(const std::string& log, const Size& s) {
  // Lines: "... size N mean Xus min Xus 50% Xus 90% Xus 99% Xus max Xus cnt N"
  const std::regex re(
      R"(size (\d+) mean ([\d.]+)us min ([\d.]+)us 50% ([\d.]+)us 90% ([\d.]+)us 99% ([\d.]+)us max ([\d.]+)us cnt (\d+))");
  std::vector<double> p50, p99, mx;
  int cnt = 0;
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
  j["size"] = SizeName(s);
  j["transport"] = "udp";
  j["implementation"] = "cyclonedds-0.10 ddsperf";
  j["rtt_p50_us"] = Percentile(p50, 0.5);
  j["rtt_p99_us"] = *std::max_element(p99.begin(), p99.end());
  j["p50_us"] = Percentile(p50, 0.5) / 2;
  j["p99_us"] = *std::max_element(p99.begin(), p99.end()) / 2;
  j["max_us"] = *std::max_element(mx.begin(), mx.end()) / 2;
  j["sent"] = cnt;
  j["received"] = cnt;
  j["note"] = "one-way = round trip / 2; per-second p50 median, p99 of the worst second";
  return j;
}

void PrintDdsperfRow(const nlohmann::json& d) {
  std::printf("%-10s %-9s ddsperf (Cyclone)            p50 %8.1f us  p99 %8.1f us  (round trip / 2)\n",
              d["size"].get<std::string>().c_str(), d["transport"].get<std::string>().c_str(), d["p50_us"].get<double>(),
              d["p99_us"].get<double>());
}

int CheckNoLoss(const nlohmann::json& out, std::string* why) {
  for (const auto& r : out["results"]) {
    // A best-effort zero-copy row may lose the frames written before its
    // reader was attached (startup_lost, shown in the row); nothing after.
    const int sent = r.value("sent", 0), received = r.value("received", 0) + r.value("startup_lost", 0);
    if (sent == 0 || received < sent || r.value("corrupt", 0) > 0) {
      *why = r.value("size", std::string()) + " " + r.value("transport", std::string()) + ": sent " +
             std::to_string(sent) + ", received " + std::to_string(received) + ", corrupt " +
             std::to_string(r.value("corrupt", 0));
      return 1;
    }
  }
  return 0;
}

}  // namespace semvs::cli::bench
