#pragma once
// The pipeline of `semvs bench faults` / `semvs bench soak` as real
// processes (stage, imaging on the simulator, dfd, servo, supervisor), each
// waited healthy in turn like `semvs up`, on a domain no test holds; the
// bench's own participant is the supervisor's client and watches health and
// the stage's state. Optionally one service runs in a namespace of its own
// (NetnsLink), every process then on the UDP-only profile and copying frames.
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "netns_link.h"
#include "semvs/common/pose.h"
#include "semvs/common/process.h"
#include "semvs/common/status.h"
#include "semvs/dds/health.h"
#include "semvs/dds/participant.h"
#include "semvs/dds/request_reply.h"

namespace semvs::bench_faults {

using SupClient = dds::Client<msg::SupervisorRequest, msg::SupervisorReply>;
using StageClient = dds::Client<msg::StageCommand, msg::StageReply>;

// The services in start order (the supervisor's `required` ones, then it).
const std::vector<std::string>& PipelineServices();

struct RigOptions {
  std::string run_dir;                 // logs (<name>.log) and run reports
  std::string bin_dir;                 // the service executables
  std::string profile = "semvs_loopback";
  std::string frame_transport = "auto";
  std::string far_service;             // the one in `link`'s namespace ("" = none)
  std::string far_profile;             // its participant profile
  const NetnsLink* link = nullptr;
  double start_timeout_s = 90;         // per service, to healthy
  bool verbose = true;                 // progress on stderr
  bool IsValid(std::string* why) const;
};

class Rig {
 public:
  explicit Rig(RigOptions o);
  ~Rig();  // stops every process (SIGCONT first: a hung one must be able to exit)

  Status Start();                                // every service, in order
  Status StartService(const std::string& name);  // one (again), waited healthy
  Process* Find(const std::string& name);
  std::vector<int> Pids();  // of the current instances, in PipelineServices() order

  dds::HealthMonitor& health() { return *health_; }
  SupClient& supervisor() { return *sup_; }
  uint32_t domain() const { return domain_; }

  // TEACH at the stage's pose now; remembers that pose as the goal's.
  Status Teach(std::chrono::seconds timeout);
  // POSITION from `offset` (moved to first) in `continuous` or step mode;
  // returns the request id once ACCEPTED.
  Result<uint64_t> StartPosition(const Pose6& offset, bool continuous);
  // Waits until a status of the run in progress reports iteration >= n.
  bool WaitIteration(uint32_t n, std::chrono::seconds timeout);
  // The final reply of `id` (any code), or the wait's error.
  Result<msg::SupervisorReply> WaitFinal(uint64_t id, std::chrono::milliseconds timeout);
  // The stage back at the taught pose (absolute move, settled).
  Status ResetStage(std::chrono::seconds timeout);
  // Reset, then POSITION from `offset`; converged or why not.
  Status PositionConverges(const Pose6& offset, bool continuous, std::chrono::seconds timeout);
  // Seconds from `since` to the first stage state published after `since`
  // (its sequence above every one queued by then) at rest; nullopt when none
  // came within `timeout`.
  std::optional<double> StageRestAfter(dds::Clock::time_point since, std::chrono::milliseconds timeout);

 private:
  std::vector<std::string> Command(const std::string& name) const;
  RigOptions o_;
  uint32_t domain_ = 0;
  int domain_lock_fd_ = -1;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::HealthMonitor> health_;
  // The clients' servers: the processes the monitor binds (a restarted one's
  // request reader must be matched before a request goes).
  std::unique_ptr<dds::WriterBinding> sup_replies_, stage_replies_;
  std::unique_ptr<SupClient> sup_;
  std::unique_ptr<StageClient> stage_;
  std::unique_ptr<dds::Reader<msg::SupervisorStatus>> status_;
  std::unique_ptr<dds::Reader<msg::StageState>> stage_state_;
  std::vector<std::unique_ptr<Process>> processes_;
  std::optional<Pose6> taught_pose_;
};

}  // namespace semvs::bench_faults
