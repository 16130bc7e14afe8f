#pragma once
// `semvs bench soak` (issue 19 item 7, docs/reliability.md): repeated
// positioning runs on the pipeline as processes; per service, what /proc
// says about its resident memory, file descriptors, threads and mapped
// /dev/shm files after every run.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "rig.h"

namespace semvs::bench_faults {

// A process's resources now, from /proc/<pid>/{status,fd,maps}.
struct ProcStats {
  bool ok = false;
  long rss_kb = 0;
  int fds = 0;
  int threads = 0;
  int shm_files = 0;  // distinct /dev/shm files it maps
};
ProcStats ReadProcStats(int pid);
// Files in /dev/shm now.
int ShmEntries();
// Least-squares slope of `y` over its index (0 with fewer than 2 points).
double SlopePerIndex(const std::vector<double>& y);

struct SoakOptions {
  double minutes = 30;
  int max_runs = 0;            // 0: no limit (the time decides)
  int warmup_runs = 1;         // runs before the baseline sample
  bool IsValid(std::string* why) const;
};

// Runs on a started, taught rig; the JSON of the soak (runs, failures, services[]).
nlohmann::json RunSoak(Rig& rig, const SoakOptions& o, bool verbose);

}  // namespace semvs::bench_faults
