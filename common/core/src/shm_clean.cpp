#include "semvs/common/shm_clean.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <set>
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

// Every file under `dir` that some process maps, from /proc/<pid>/maps.
// A process whose maps this user may not read (another user's, or one the
// sandbox hides, like pid 1 here) is taken as no peer: a service and its
// peers run as one user. nullopt when /proc cannot be read at all.
std::optional<std::set<std::string>> MappedFilesUnder(const std::string& dir) {
  std::set<std::string> out;
  std::error_code ec;
  const std::string prefix = fs::weakly_canonical(dir, ec).string() + "/";
  const std::string self = "/proc/self/maps";
  if (!std::ifstream(self)) return std::nullopt;  // no /proc: nobody can tell
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string pid = e.path().filename().string();
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream maps(e.path() / "maps");
    if (!maps) continue;  // exited meanwhile, or not ours to read (above)
    std::string line;
    while (std::getline(maps, line)) {
      const auto at = line.find(prefix);
      if (at == std::string::npos) continue;
      std::string path = line.substr(at);
      if (const auto del = path.find(" (deleted)"); del != std::string::npos) path.resize(del);
      out.insert(path);
    }
  }
  return out;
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
  // A dead process's port that a live process still maps loses only its
  // lock files; its segment stays. The peers keep that port open to send to
  // the dead process, and a restarted service very often takes the same port
  // number again. Fast DDS 2.9 marks the old port dead (so that its senders
  // open the new one) only when the new owner finds the segment without a
  // lock file and the old listeners fail its health check; with a stale
  // unlocked `_el` it resets the port as a "zombie" without marking it, and
  // with no segment it just makes a new one — both leave the peers pushing
  // into the old port forever: the restarted service never heard from them
  // (never seen healthy, its grabs never answered).
  std::optional<std::optional<std::set<std::string>>> mapped_cache;
  const auto mapped_by_anyone = [&](const fs::path& p) {
    if (!mapped_cache) mapped_cache = MappedFilesUnder(dir);
    if (!*mapped_cache) return true;  // cannot tell: keep it
    std::error_code ec2;
    return (*mapped_cache)->count(fs::weakly_canonical(p, ec2).string()) > 0;
  };
  for (const auto& lock : locks) {
    if (!OlderThan(lock, min_age_s) || HeldByALiveProcess(lock)) {
      ++report.in_use;
      continue;
    }
    const std::string name = lock.filename().string();
    const fs::path data = lock.parent_path() / name.substr(0, name.size() - 3);
    const bool port = name.rfind("fastrtps_port", 0) == 0;
    const fs::path shared_lock = lock.parent_path() / (data.filename().string() + "_sl");
    if (port && mapped_by_anyone(data)) {
      Remove(lock, &report);
      Remove(shared_lock, &report);
      continue;
    }
    Remove(data, &report);
    Remove(lock, &report);
    if (port) {
      Remove(shared_lock, &report);
      Remove(lock.parent_path() / ("sem." + data.filename().string() + "_mutex"), &report);
    }
  }
  // Ports left without lock files (above, or by older cleaners) that nobody
  // maps any more go too.
  static const std::regex kPort("^fastrtps_port[0-9]{1,5}$");
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const fs::path p = e.path();
    const std::string name = p.filename().string();
    if (!std::regex_match(name, kPort) || fs::exists(p.string() + "_el") || fs::exists(p.string() + "_sl") ||
        !OlderThan(p, min_age_s) || mapped_by_anyone(p))
      continue;
    Remove(p, &report);
    Remove(p.parent_path() / ("sem." + name + "_mutex"), &report);
  }
  // Data-sharing segments (zero-copy frames, one per writer) have no lock
  // file: a segment no process maps any more, and older than min_age_s, is a
  // dead writer's. Left alone when some process's maps cannot be read.
  static const std::regex kDataSharing("^fast_datasharing_[0-9a-f.]+_[0-9a-f.]+$");
  std::vector<fs::path> segments;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (std::regex_match(e.path().filename().string(), kDataSharing)) segments.push_back(e.path());
  if (segments.empty()) return report;
  for (const auto& seg : segments) {
    if (!OlderThan(seg, min_age_s) || mapped_by_anyone(seg)) {
      ++report.in_use;
      continue;
    }
    Remove(seg, &report);
  }
  return report;
}

}  // namespace semvs
