#pragma once
// A child process whose stdout and stderr go to a log file. Used by the
// launcher (`semvs up`, the demo) and by the service-level test harness.
#include <sys/types.h>

#include <chrono>
#include <map>
#include <string>
#include <vector>

namespace semvs {

class Process {
 public:
  // Starts `executable` with `args` and extra environment `env`; throws
  // InputError when the executable does not exist.
  Process(std::string name, const std::string& executable, const std::vector<std::string>& args,
          const std::map<std::string, std::string>& env, const std::string& log_path);
  ~Process();  // stops the process (SIGTERM, then SIGKILL) if still running
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  pid_t pid() const { return pid_; }
  bool Running();
  // SIGTERM, wait up to `grace`, then SIGKILL. Returns the exit code (128+signal if signalled).
  int Stop(std::chrono::milliseconds grace = std::chrono::milliseconds(5000));
  void Kill();  // SIGKILL: a crash as the rest of the system sees it
  // Waits (on a pidfd) for the process to exit; -1 on timeout.
  int Wait(std::chrono::milliseconds timeout);
  int exit_code() const { return exit_code_; }
  std::string Log() const;  // the captured output
  const std::string& name() const { return name_; }
  const std::string& log_path() const { return log_path_; }

 private:
  int Reap(int status);
  std::string name_;
  std::string log_path_;
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

}  // namespace semvs
