#pragma once
// Starts the services of a deployment file as separate processes on this
// host, in the file's order, waiting for each to report healthy before the
// next; watches them; stops them all (reverse order) on request. Never
// restarts a service silently: a death is reported with its exit code and log.
#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semvs/common/process.h"
#include "semvs/common/status.h"
#include "semvs/dds/health.h"
#include "semvs/dds/participant.h"

namespace semvs::launcher {

struct ServiceSpec {
  std::string name;                 // also the health topic key
  std::string executable;           // default: <bin dir>/semvs-<name>
  std::vector<std::string> args;
  double start_timeout_s = 30;
};

struct Deployment {
  std::string profile = "semvs_loopback";
  std::vector<ServiceSpec> services;
};

// Parses a deployment YAML (see deploy/local.yaml); throws InputError.
Deployment LoadDeployment(const std::string& path, const std::string& bin_dir);
// Keeps only the named services (in file order); refuses unknown names.
Deployment Select(const Deployment& d, const std::vector<std::string>& only);

struct LaunchOptions {
  uint32_t domain_id = 0;
  std::string log_dir;              // one <name>.log per service
  std::vector<std::string> extra_args;  // appended to every service's args
  std::map<std::string, std::vector<std::string>> service_args;  // appended to one service's args
  bool verbose = true;              // progress lines on stderr
};

class Launcher {
 public:
  Launcher(Deployment deployment, LaunchOptions options);
  ~Launcher();  // stops everything still running

  // Starts every service in order; on the first failure stops those started
  // and returns the reason (with the tail of the failing service's log).
  Status StartAll();
  // Blocks until a termination signal (→ ok) or a service dies (→ error naming it).
  Status Watch();
  // The name of a dead service, if any.
  std::optional<std::string> FirstDead();
  void StopAll();
  Process* Find(const std::string& name);
  // Starts one more instance of a stopped service (tests, demo's restart).
  Status Restart(const std::string& name);
  dds::HealthMonitor& health() { return *health_; }
  dds::Participant& participant() { return *participant_; }
  const Deployment& deployment() const { return deployment_; }

 private:
  Status StartOne(const ServiceSpec& spec);

  Deployment deployment_;
  LaunchOptions options_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::HealthMonitor> health_;
  std::vector<std::unique_ptr<Process>> processes_;
};

std::string LogTail(const Process& p, int lines = 15);

}  // namespace semvs::launcher
