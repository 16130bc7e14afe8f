#pragma once
// Removes the shared-memory files that Fast DDS processes left behind when
// they died without closing (kill -9, a crash): each segment
// `fastrtps_<16 hex>` and port `fastrtps_port<N>` has a lock file `_el` that
// its owner holds with flock(2) while alive (a port's `_sl` file is not a
// liveness sign: it may be unlocked while the port is in use). A lock file
// nobody holds means its owner is gone — the rule of Fast DDS's own
// `fastdds shm clean`. Files of live processes are never touched, and files
// younger than `min_age_s` are left alone so a process that is creating a
// segment at this very moment (file made, lock not yet taken) keeps it.
// A dead process's port that a live process still maps loses only its lock
// files: Fast DDS retires it when a new owner takes the same port number and
// its health check fails (its peers then open the new port), which it does
// only for a segment with no lock file (shm_clean.cpp). Lock-less ports
// nobody maps any more are removed.
// Data-sharing segments `fast_datasharing_<guid>` (one per zero-copy writer)
// have no lock file: one that no process maps (/proc/<pid>/maps) is a dead
// writer's. That needs every process that may map it visible in /proc (one
// PID namespace per /dev/shm, one user: processes whose maps this user may
// not read are taken as no peers); without /proc none is removed.
#include <string>
#include <vector>

namespace semvs {

struct ShmCleanReport {
  std::vector<std::string> removed;  // file names removed
  int in_use = 0;                    // segments and ports whose owner is alive
};

ShmCleanReport CleanStaleFastDdsShm(const std::string& dir = "/dev/shm", double min_age_s = 1.0);

}  // namespace semvs
