#include "soak.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "semvs/common/pose.h"

namespace semvs::bench_faults {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

ProcStats ReadProcStats(int pid) {
  ProcStats s;
  const std::string base = "/proc/" + std::to_string(pid);
  std::ifstream status(base + "/status");
  if (!status) return s;
  for (std::string line; std::getline(status, line);) {
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "VmRSS:") in >> s.rss_kb;
    if (key == "Threads:") in >> s.threads;
  }
  std::error_code ec;
  for (auto it = fs::directory_iterator(base + "/fd", ec); !ec && it != fs::directory_iterator(); it.increment(ec))
    ++s.fds;
  std::ifstream maps(base + "/maps");
  std::set<std::string> shm;
  for (std::string line; std::getline(maps, line);) {
    const auto at = line.find("/dev/shm/");
    if (at != std::string::npos) shm.insert(line.substr(at));
  }
  s.shm_files = static_cast<int>(shm.size());
  s.ok = true;
  return s;
}

int ShmEntries() {
  int n = 0;
  std::error_code ec;
  for (auto it = fs::directory_iterator("/dev/shm", ec); !ec && it != fs::directory_iterator(); it.increment(ec)) ++n;
  return n;
}

double SlopePerIndex(const std::vector<double>& y) {
  const size_t n = y.size();
  if (n < 2) return 0;
  double mx = 0, my = 0;
  for (size_t i = 0; i < n; ++i) mx += static_cast<double>(i), my += y[i];
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < n; ++i) {
    sxy += (static_cast<double>(i) - mx) * (y[i] - my);
    sxx += (static_cast<double>(i) - mx) * (static_cast<double>(i) - mx);
  }
  return sxy / sxx;
}

bool SoakOptions::IsValid(std::string* why) const {
  std::string w;
  if (!(std::isfinite(minutes) && minutes > 0 && minutes <= 24 * 60)) w = "--minutes must be in (0, 1440]";
  else if (max_runs < 0) w = "--max-runs must be >= 0";
  else if (warmup_runs < 0 || warmup_runs > 100) w = "--warmup-runs must be in [0, 100]";
  if (why) *why = w;
  return w.empty();
}

namespace {

// The run's start: a few offsets in turn, step and continuous alternating.
Pose6 StartOf(int run) {
  static const Pose6 starts[] = {{3, -2, 20, 0, 0, 1.0 * kDegToRad},
                                 {-4, 2, -15, 0, 0, -0.8 * kDegToRad},
                                 {2, 3, 10, 0, 0, 0.5 * kDegToRad}};
  return starts[run % 3];
}

// A process's stats once its thread and fd counts read the same twice,
// 50 ms apart (at most 2 s): right after a run's reply the supervisor's
// worker thread is still ending, a transient the growth figures must not count.
ProcStats SettledStats(int pid) {
  ProcStats last = ReadProcStats(pid);
  for (int i = 0; i < 40; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // polling /proc: no event to wait on
    const ProcStats now = ReadProcStats(pid);
    if (now.threads == last.threads && now.fds == last.fds) return now;
    last = now;
  }
  return last;
}

struct Series {
  std::vector<ProcStats> samples;  // the baseline, then one per run
};

nlohmann::json ServiceJson(const std::string& name, const Series& s) {
  std::vector<double> rss;
  for (const auto& p : s.samples) rss.push_back(static_cast<double>(p.rss_kb));
  const ProcStats& a = s.samples.front();
  const ProcStats& b = s.samples.back();
  auto triple = [](int x, int y) { return nlohmann::json{{"start", x}, {"end", y}, {"growth", y - x}}; };
  return {{"name", name},
          {"rss_growth_kb_per_run", SlopePerIndex(rss)},
          {"rss_kb", {{"start", a.rss_kb}, {"end", b.rss_kb}, {"growth", b.rss_kb - a.rss_kb}}},
          {"fds", triple(a.fds, b.fds)},
          {"threads", triple(a.threads, b.threads)},
          {"shm_files", triple(a.shm_files, b.shm_files)},
          {"samples", s.samples.size()}};
}

}  // namespace

nlohmann::json RunSoak(Rig& rig, const SoakOptions& o, bool verbose) {
  const auto t0 = dds::Clock::now();
  const auto end = t0 + std::chrono::milliseconds(static_cast<int64_t>(o.minutes * 60000));
  const std::vector<int> pids = rig.Pids();
  std::vector<Series> series(pids.size());
  int runs = 0, failures = 0, shm_start = 0;
  std::vector<std::string> failure_messages;
  auto sample = [&] {
    for (size_t i = 0; i < pids.size(); ++i) series[i].samples.push_back(SettledStats(pids[i]));
  };
  if (o.warmup_runs == 0) {
    sample();
    shm_start = ShmEntries();
  }
  for (int i = 0; dds::Clock::now() < end && (o.max_runs == 0 || runs < o.max_runs); ++i) {
    const bool continuous = i % 2 == 1;
    Status s = rig.PositionConverges(StartOf(i), continuous, 600s);
    ++runs;  // every run counts, the warm-up ones too
    if (!s.ok()) {
      ++failures;
      if (failure_messages.size() < 10) failure_messages.push_back(s.message());
    }
    if (i + 1 < o.warmup_runs) continue;
    sample();  // the baseline after the warm-up, then one per run
    if (i + 1 == o.warmup_runs) shm_start = ShmEntries();
    if (verbose)
      std::fprintf(stderr, "[soak] run %d (%s) %s; supervisor rss %ld kB\n", runs, continuous ? "continuous" : "step",
                   s.ok() ? "converged" : s.message().c_str(), series.back().samples.back().rss_kb);
  }
  if (series.front().samples.empty()) {  // not even the warm-up fitted the time
    sample();
    shm_start = ShmEntries();
  }
  nlohmann::json out{{"runs", runs}, {"failures", failures}, {"warmup_runs", o.warmup_runs},
                     {"measured_runs", static_cast<int>(series.front().samples.size()) - 1},
                     {"minutes", std::chrono::duration<double>(dds::Clock::now() - t0).count() / 60},
                     {"failure_messages", failure_messages},
                     {"dev_shm_entries", {{"start", shm_start}, {"end", ShmEntries()}, {"growth", ShmEntries() - shm_start}}}};
  out["services"] = nlohmann::json::array();
  for (size_t i = 0; i < pids.size(); ++i) out["services"].push_back(ServiceJson(PipelineServices()[i], series[i]));
  return out;
}

}  // namespace semvs::bench_faults
