#pragma once
// Shared pieces of `semvs bench transport` (bench_transport*.cpp): timing,
// the peer pair runner, ddsperf's output, the zero-copy rows and the lab
// (two network namespaces) run.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace semvs::cli::bench {

struct Size {
  int w, h;
};
std::string SizeName(const Size& s);

// CLOCK_MONOTONIC in ns (shared by the processes of one host).
int64_t MonotonicNs();
// CPU time this process has used so far (user + system, all threads), µs.
double ProcessCpuUs();
double Percentile(std::vector<double> v, double q);
// The last JSON object line of a peer's log (not the {"ready":...} line).
nlohmann::json LastJsonLine(const std::string& log);
std::string ReadFile(const std::string& path);

// One publisher/subscriber measurement: both peers started (subscriber
// first), waited for, their last JSON lines merged into a result row.
struct PairSpec {
  std::string tag;                        // log file stem
  std::vector<std::string> pub_cmd;       // executable and arguments
  std::vector<std::string> sub_cmd;
  std::map<std::string, std::string> env;
  double seconds = 0;                     // of frames at `rate_hz`
};
nlohmann::json RunPair(const PairSpec& spec, const std::string& dir);
// The row of a pair's peer outputs: sent, received, latency, CPU per frame.
nlohmann::json MakeRow(const Size& s, const std::string& transport, double rate_hz, double seconds,
                       const nlohmann::json& pub, const nlohmann::json& sub);
void PrintRow(const nlohmann::json& r);

// ddsperf's ping log → one-way figures (round trip / 2, first second
// dropped as warm-up); null when the log holds no result line.
nlohmann::json ParseDdsperfPing(const std::string& log, const Size& s);
void PrintDdsperfRow(const nlohmann::json& d);

// The zero-copy row on one host (FrameS/M/L, data sharing, loans).
// `reader`: "reliable" (transport "zero-copy") or "best-effort" ("zero-copy-best-effort").
nlohmann::json RunZeroCopyRow(const std::string& self, const Size& s, double seconds, double rate_hz, int domain,
                              const std::string& dir, const std::string& reader);

// `--lab`: two network namespaces joined by a veth pair, a discovery
// server, the semvs_lab profile, ddsperf over the same link. Returns the
// process exit code (77: namespaces cannot be made here).
struct LabOptions {
  double seconds = 5;
  bool smoke = false;
  bool no_ddsperf = false;
  int mtu = 1500;                  // of the veth pair (9000: a jumbo-frame rig LAN)
  std::vector<std::string> cases;  // "WxH@HZ"; empty: 512x512@30, 1024x768@30, 2048x2048@10
};
int RunLabBench(const LabOptions& o, const std::string& self, nlohmann::json* out, std::string* why);

// Exit code 1 and a message when a row lost frames (or sent none).
int CheckNoLoss(const nlohmann::json& out, std::string* why);

}  // namespace semvs::cli::bench
