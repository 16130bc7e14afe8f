#pragma once
// Run reports accumulate (~2 MB a run): the supervisor keeps the newest ones
// within a count and a total size, and numbers a new run after the highest
// existing one so a restart never overwrites an earlier run's report.
#include <cstdint>
#include <string>
#include <vector>

namespace semvs::supervisor {

struct ReportRetention {
  int keep_runs = 100;            // newest run-N folders kept (≥ 1)
  double max_total_mb = 1000;     // and at most this much in all (> 0)
  bool IsValid(std::string* why) const;
};

// `<report_dir>/run-<N>` with N one above the highest run-N already there.
std::string NextRunDir(const std::string& report_dir);

// Removes the oldest run-N folders (by N) beyond `keep_runs`, then more of
// the oldest until the rest fit in `max_total_mb`; the newest run is always
// kept. Other files in `report_dir` are left alone. Returns what it removed.
std::vector<std::string> PruneReports(const std::string& report_dir, const ReportRetention& retention);

}  // namespace semvs::supervisor
