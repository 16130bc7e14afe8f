#include "semvs/common/shm_clean.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <regex>
#include <system_error>

namespace semvs {
namespace {

namespace fs = std::filesystem;

// True when someone holds the lock (or the file cannot be opened: be safe).
bool HeldByALiveProcess(const fs::path& lock_file) {
  const int fd = ::open(lock_file.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return true;
  const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  if (!held) ::flock(fd, LOCK_UN);
  ::close(fd);
  return held;
}

bool OlderThan(const fs::path& p, double min_age_s) {
  std::error_code ec;
  const auto t = fs::last_write_time(p, ec);
  if (ec) return false;
  const auto age = fs::file_time_type::clock::now() - t;
  return std::chrono::duration<double>(age).count() >= min_age_s;
}

void Remove(const fs::path& p, ShmCleanReport* report) {
  std::error_code ec;
  if (fs::remove(p, ec) && !ec) report->removed.push_back(p.filename().string());
}

}  // namespace

ShmCleanReport CleanStaleFastDdsShm(const std::string& dir, double min_age_s) {
  static const std::regex kSegmentLock("^fastrtps_[0-9a-z]{16}_el$");
  // Ports: only the `_el` lock tells (a live port may leave its `_sl` file
  // unlocked); `_sl` goes with its port.
  static const std::regex kPortLock("^fastrtps_port[0-9]{1,5}_el$");
  ShmCleanReport report;
  std::error_code ec;
  std::vector<fs::path> locks;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, kSegmentLock) || std::regex_match(name, kPortLock)) locks.push_back(e.path());
  }
  for (const auto& lock : locks) {
    if (!OlderThan(lock, min_age_s) || HeldByALiveProcess(lock)) {
      ++report.in_use;
      continue;
    }
    const std::string name = lock.filename().string();
    const fs::path data = lock.parent_path() / name.substr(0, name.size() - 3);
    const bool port = name.rfind("fastrtps_port", 0) == 0;
    Remove(data, &report);
    Remove(lock, &report);
    if (port) {
      Remove(lock.parent_path() / (data.filename().string() + "_sl"), &report);
      Remove(lock.parent_path() / ("sem." + data.filename().string() + "_mutex"), &report);
    }
  }
  return report;
}

}  // namespace semvs
