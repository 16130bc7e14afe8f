#include "rig.h"

#include "semvs/common/domain_lock.h"

#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "semvs/common/domain_lock.h"
#include "semvs/common/shm_clean.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/topics.h"

namespace semvs::bench_faults {

using namespace std::chrono_literals;
namespace topics = dds::topics;

const std::vector<std::string>& PipelineServices() {
  static const std::vector<std::string> s{"stage", "imaging", "dfd", "servo", "supervisor"};
  return s;
}

bool RigOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (run_dir.empty()) return fail("run_dir must be set");
  if (!std::filesystem::is_directory(bin_dir)) return fail("no bin directory " + bin_dir);
  if (!far_service.empty() && (link == nullptr || far_profile.empty()))
    return fail("far_service '" + far_service + "' needs a link and a far_profile");
  if (!far_service.empty()) {
    bool known = false;
    for (const auto& s : PipelineServices()) known = known || s == far_service;
    if (!known) return fail("far_service: unknown service '" + far_service + "'");
  }
  if (!(start_timeout_s > 0 && start_timeout_s < 3600)) return fail("start_timeout_s must be in (0, 3600)");
  return true;
}

Rig::Rig(RigOptions o) : o_(std::move(o)) {
  std::string why;
  SEMVS_THROW_UNLESS(o_.IsValid(&why), "bench rig: " << why);
  // A domain no service test or other bench holds now.
  domain_ = 10 + static_cast<uint32_t>(getpid()) % 200;
  domain_lock_fd_ = ClaimTestDomain(&domain_);
  SEMVS_THROW_UNLESS(domain_lock_fd_ >= 0, "bench rig: every DDS domain in [10, 209] is held by a test");
  std::filesystem::create_directories(o_.run_dir);
  dds::ParticipantOptions po;
  po.domain_id = domain_;
  po.profile = o_.profile;
  po.name = "semvs-bench-faults";
  participant_ = std::make_unique<dds::Participant>(po);
  health_ = std::make_unique<dds::HealthMonitor>(*participant_);
  sup_replies_ = std::make_unique<dds::WriterBinding>(*health_, "supervisor", "supervisor replies");
  stage_replies_ = std::make_unique<dds::WriterBinding>(*health_, "stage", "stage replies");
  sup_ = std::make_unique<SupClient>(*participant_, topics::kSupervisorRequest);
  stage_ = std::make_unique<StageClient>(*participant_, topics::kStageCommand);
  sup_->BindServer(*sup_replies_);
  stage_->BindServer(*stage_replies_);
  status_ = participant_->MakeReader<msg::SupervisorStatus>(topics::kSupervisorStatus, dds::qos::kCommand);
  stage_state_ = participant_->MakeReader<msg::StageState>(topics::kStageState, dds::qos::kState);
}

Rig::~Rig() {
  for (auto& p : processes_)
    if (p->Running()) ::kill(p->pid(), SIGCONT);
  for (auto it = processes_.rbegin(); it != processes_.rend(); ++it)
    if ((*it)->Running()) (*it)->Stop(5000ms);
  processes_.clear();
  sup_.reset();
  stage_.reset();
  sup_replies_.reset();
  stage_replies_.reset();
  status_.reset();
  stage_state_.reset();
  health_.reset();
  participant_.reset();
  if (domain_lock_fd_ >= 0) ::close(domain_lock_fd_);
}

// The service's command line; the far one through `ip netns exec`.
std::vector<std::string> Rig::Command(const std::string& name) const {
  const bool far = name == o_.far_service;
  std::vector<std::string> c{o_.bin_dir + "/semvs-" + name, "--domain", std::to_string(domain_), "--profile",
                             far ? o_.far_profile : o_.profile, "--frame-transport", o_.frame_transport};
  if (name == "stage") c.insert(c.end(), {"--set", "rate_hz=100"});
  if (name == "imaging") c.insert(c.end(), {"--scenario", "thesis-sem-1000x"});
  if (name == "supervisor")
    c.insert(c.end(), {"--set", "report_dir=" + o_.run_dir + "/reports", "--set", "max_iterations=300"});
  return far ? o_.link->InFar(c) : c;
}

Status Rig::StartService(const std::string& name) {
  const std::vector<std::string> cmd = Command(name);
  const std::string log = o_.run_dir + "/" + name + "-" + std::to_string(processes_.size()) + ".log";
  const auto t0 = dds::Clock::now();
  try {
    processes_.push_back(std::make_unique<Process>(name, cmd.front(), std::vector<std::string>(cmd.begin() + 1, cmd.end()),
                                                   std::map<std::string, std::string>{{"SEMVS_DOMAIN", std::to_string(domain_)}},
                                                   log));
  } catch (const std::exception& e) {
    return Failed(name + ": " + e.what());
  }
  Process& p = *processes_.back();
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(o_.start_timeout_s * 1000));
  while (!health_->WaitHealthy(name, 200ms)) {
    if (!p.Running()) return Failed(name + " exited with code " + std::to_string(p.exit_code()) + " (log " + log + ")");
    if (dds::Clock::now() - t0 > timeout) return Failed(name + " not healthy in time (log " + log + ")");
  }
  if (o_.verbose)
    std::fprintf(stderr, "  %-10s healthy in %.1f s (pid %d)%s\n", name.c_str(),
                 std::chrono::duration<double>(dds::Clock::now() - t0).count(), static_cast<int>(p.pid()),
                 name == o_.far_service ? " in its own namespace" : "");
  return Status::Ok();
}

Status Rig::Start() {
  CleanStaleFastDdsShm();
  for (const auto& s : PipelineServices())
    if (Status st = StartService(s); !st.ok()) return st;
  // Every call of the supervisor's client ends within ~0.1 s of its loss.
  sup_->SetWaitCheck([this] {
    if (!health_->IsHealthy("supervisor"))
      throw std::runtime_error("the supervisor service is gone (no health within its 1 s lease)");
  });
  return status_->WaitForMatch(1, 30s) ? Status::Ok() : Failed("no supervisor status writer matched");
}

Process* Rig::Find(const std::string& name) {
  for (auto it = processes_.rbegin(); it != processes_.rend(); ++it)
    if ((*it)->name() == name) return it->get();
  return nullptr;
}

std::vector<int> Rig::Pids() {
  std::vector<int> pids;
  for (const auto& s : PipelineServices()) {
    Process* p = Find(s);
    pids.push_back(p ? static_cast<int>(p->pid()) : -1);
  }
  return pids;
}

}  // namespace semvs::bench_faults
