#include "report/retention.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <system_error>

namespace semvs::supervisor {
namespace {

namespace fs = std::filesystem;

// run-N folders by N (ascending); anything else is not ours to touch.
std::map<uint64_t, fs::path> RunDirs(const std::string& report_dir) {
  std::map<uint64_t, fs::path> runs;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(report_dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("run-", 0) != 0 || name.size() == 4 || !e.is_directory(ec)) continue;
    const std::string digits = name.substr(4);
    if (digits.size() > 18 || !std::all_of(digits.begin(), digits.end(), ::isdigit)) continue;
    runs[std::stoull(digits)] = e.path();
  }
  return runs;
}

uint64_t BytesIn(const fs::path& dir) {
  uint64_t bytes = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file(ec)) bytes += it->file_size(ec);
  return bytes;
}

}  // namespace

bool ReportRetention::IsValid(std::string* why) const {
  if (keep_runs < 1) return *why = "report_keep_runs must be >= 1", false;
  if (!(max_total_mb > 0) || max_total_mb > 1e7) return *why = "report_max_total_mb must lie in (0, 1e7]", false;
  return true;
}

std::string NextRunDir(const std::string& report_dir) {
  const auto runs = RunDirs(report_dir);
  const uint64_t next = runs.empty() ? 1 : runs.rbegin()->first + 1;
  return (fs::path(report_dir) / ("run-" + std::to_string(next))).string();
}

std::vector<std::string> PruneReports(const std::string& report_dir, const ReportRetention& retention) {
  auto runs = RunDirs(report_dir);
  std::vector<std::pair<fs::path, uint64_t>> ordered;  // oldest first
  uint64_t total = 0;
  for (const auto& [n, path] : runs) {
    ordered.emplace_back(path, BytesIn(path));
    total += ordered.back().second;
  }
  const auto max_bytes = static_cast<uint64_t>(retention.max_total_mb * 1024 * 1024);
  std::vector<std::string> removed;
  size_t left = ordered.size();
  for (size_t i = 0; i + 1 < ordered.size(); ++i) {  // never the newest
    if (left <= static_cast<size_t>(retention.keep_runs) && total <= max_bytes) break;
    std::error_code ec;
    fs::remove_all(ordered[i].first, ec);
    if (ec) continue;
    removed.push_back(ordered[i].first.string());
    total -= ordered[i].second;
    --left;
  }
  return removed;
}

}  // namespace semvs::supervisor
