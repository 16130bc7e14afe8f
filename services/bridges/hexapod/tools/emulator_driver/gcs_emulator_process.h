#pragma once
// Runs tests/bridges/gcs_emulator.py (a GCS 2.0 hexapod controller emulator
// on 127.0.0.1) as a child process and talks to its control port (drop /
// freeze / delay / error / history / state). For tests and the benchmark.
#include <memory>
#include <string>
#include <vector>

#include "semvs/common/process.h"

namespace semvs::bridges::testing {

class GcsEmulator {
 public:
  // Starts the emulator with extra arguments; waits (≤ 10 s) until it listens.
  // Throws std::runtime_error if it does not come up.
  explicit GcsEmulator(const std::vector<std::string>& args = {}, const std::string& log_dir = "");
  // The emulator script: $SEMVS_ROOT (or the source tree)/tests/bridges/gcs_emulator.py.
  static std::string Script();
  ~GcsEmulator();

  int port() const { return port_; }
  // One control request, its one-line answer ("ok" / data); multi-line
  // answers (history) are joined with '\n' up to the "end" line.
  std::string Control(const std::string& request);
  // Every GCS command received since the last Clear(), one per entry.
  std::vector<std::string> History();
  void Clear() { Control("clear"); }
  // Commands starting with `prefix` in History().
  std::vector<std::string> Sent(const std::string& prefix);
  // Reception times (steady clock, s: CLOCK_MONOTONIC as in this process) of
  // the commands starting with `prefix` since the last Clear().
  std::vector<double> SentTimes(const std::string& prefix);
  // Positions X Y Z U V W (mm, deg) and whether it is moving (the yardstick).
  std::vector<double> Positions(bool* moving = nullptr);
  Process& process() { return *process_; }

 private:
  std::unique_ptr<Process> process_;
  int port_ = 0;
  int control_port_ = 0;
  int control_fd_ = -1;
  std::string dir_;
};

}  // namespace semvs::bridges::testing
