#pragma once
// Service-level test harness: start real service processes on a private DDS
// domain derived from the running test, wait for them to report healthy,
// exchange samples with them, stop them and collect exit codes and logs.
//
//   TEST(Stage, RelativeMove) {
//     semvs::testing::ServiceTest t;                 // domain from the test name
//     auto& stage = t.Start("stage", {"--set", "rate_hz=100"});
//     ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
//     auto client = t.participant().MakeWriter<...>(...);
//     ...
//     EXPECT_EQ(stage.Stop(), 0) << stage.Log();
//   }
#include <sys/types.h>

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "semvs/common/process.h"
#include "semvs/dds/health.h"
#include "semvs/dds/participant.h"

namespace semvs::testing {

using namespace std::chrono_literals;  // NOLINT: test-only header

// Folder of the built executables (build/bin).
std::string BinDir();
// A domain id in [10, 209] derived from the current gtest test's full name,
// so parallel tests do not share a domain.
uint32_t TestDomainId();

using semvs::Process;

// A test's private world: a domain, a participant for the test itself, a
// health monitor, and the service processes it started.
class ServiceTest {
 public:
  explicit ServiceTest(const std::string& profile = "semvs_loopback");
  ~ServiceTest();

  uint32_t domain() const { return domain_; }
  dds::Participant& participant() { return *participant_; }
  dds::HealthMonitor& health() { return *health_; }

  // Starts build/bin/semvs-<service> with --domain and `args`.
  Process& Start(const std::string& service, const std::vector<std::string>& args = {});
  // Starts any executable (full path) on this test's domain (SEMVS_DOMAIN set).
  Process& StartExecutable(const std::string& name, const std::string& executable,
                           const std::vector<std::string>& args = {});
  bool WaitHealthy(const std::string& service, std::chrono::milliseconds timeout = 20s);
  // The most recently started process of that name (nullptr if none).
  Process* Find(const std::string& name);
  const std::string& log_dir() const { return log_dir_; }

 private:
  uint32_t domain_;
  int domain_lock_fd_ = -1;  // held while the test runs (see ClaimDomain)
  std::string log_dir_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::HealthMonitor> health_;
  std::vector<std::unique_ptr<Process>> processes_;
};

}  // namespace semvs::testing
