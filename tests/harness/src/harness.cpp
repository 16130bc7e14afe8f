#include "semvs/testing/harness.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "semvs/common/domain_lock.h"

namespace semvs::testing {

std::string BinDir() { return SEMVS_TEST_BIN_DIR; }

uint32_t TestDomainId() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "semvs";
  // FNV-1a: stable across runs and compilers.
  uint32_t h = 2166136261u;
  for (unsigned char c : name) h = (h ^ c) * 16777619u;
  return 10 + h % 200;
}


ServiceTest::ServiceTest(const std::string& profile) : domain_(TestDomainId()) {
  domain_lock_fd_ = ClaimTestDomain(&domain_);
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  log_dir_ = std::string(SEMVS_TEST_LOG_DIR) + "/" +
             (info ? std::string(info->test_suite_name()) + "." + info->name() : "test");
  std::filesystem::create_directories(log_dir_);
  dds::ParticipantOptions o;
  o.domain_id = domain_;
  o.profile = profile;
  o.name = "semvs-test";
  participant_ = std::make_unique<dds::Participant>(o);
  health_ = std::make_unique<dds::HealthMonitor>(*participant_);
}

ServiceTest::~ServiceTest() {
  for (auto it = processes_.rbegin(); it != processes_.rend(); ++it) (*it)->Stop(3000ms);
  processes_.clear();
  health_.reset();
  participant_.reset();
  if (domain_lock_fd_ >= 0) ::close(domain_lock_fd_);
}

Process& ServiceTest::Start(const std::string& service, const std::vector<std::string>& args) {
  std::vector<std::string> a{"--domain", std::to_string(domain_)};
  a.insert(a.end(), args.begin(), args.end());
  return StartExecutable(service, BinDir() + "/semvs-" + service, a);
}

Process& ServiceTest::StartExecutable(const std::string& name, const std::string& executable,
                                      const std::vector<std::string>& args) {
  std::map<std::string, std::string> env{{"SEMVS_DOMAIN", std::to_string(domain_)},
                                         {"SEMVS_ROOT", SEMVS_SOURCE_ROOT}};
  processes_.push_back(std::make_unique<Process>(name, executable, args, env, log_dir_ + "/" + name + ".log"));
  return *processes_.back();
}

Process* ServiceTest::Find(const std::string& name) {
  for (auto it = processes_.rbegin(); it != processes_.rend(); ++it)
    if ((*it)->name() == name) return it->get();
  return nullptr;
}

bool ServiceTest::WaitHealthy(const std::string& service, std::chrono::milliseconds timeout) {
  return health_->WaitHealthy(service, timeout);
}

}  // namespace semvs::testing
