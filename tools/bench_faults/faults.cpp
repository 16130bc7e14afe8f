#include "faults.h"

#include <signal.h>

#include <cmath>
#include <cstdio>
#include <thread>

#include "semvs/common/pose.h"

namespace semvs::bench_faults {

using namespace std::chrono_literals;
using Ms = std::chrono::milliseconds;

namespace {

// A start far enough out that the run is still iterating when the fault
// comes; the recovery run's start is closer (it must converge).
const Pose6 kFaultOffset{8, 3, 60, 0, 0, 3.0 * kDegToRad};
const Pose6 kRecoveryOffset{2, 1, 10, 0, 0, 0.5 * kDegToRad};
// StopStageMs waits this long for a state after the stop before it says "stage lost?".
constexpr double kSupervisorStopWaitS = 2.0;

double Since(dds::Clock::time_point t) { return std::chrono::duration<double>(dds::Clock::now() - t).count(); }

// Injects the fault and ends it (resume, heal) once its hold time is over.
class Injector {
 public:
  Injector(Rig& rig, std::string service, Fault fault, NetnsLink* link, double hold_s)
      : rig_(rig), service_(std::move(service)), fault_(fault), link_(link), hold_s_(hold_s) {}
  ~Injector() {
    std::string ignored;
    EndNow(&ignored);
  }

  Status Inject() {
    Process* p = rig_.Find(service_);
    if (!p || !p->Running()) return Failed(service_ + " is not running");
    pid_ = p->pid();
    std::string why;
    t_fault_ = dds::Clock::now();
    switch (fault_) {
      case Fault::kKill: p->Kill(); ended_ = true; break;
      case Fault::kHang: ::kill(pid_, SIGSTOP); break;
      case Fault::kPartition:
        if (!link_ || !link_->SetFarLink(false, &why)) return Failed("partition: " + why);
        break;
    }
    injected_ = true;
    return Status::Ok();
  }
  // Ends a hang or a partition when its hold time is over.
  void Poll() {
    std::string why;
    if (!ended_ && Since(t_fault_) >= hold_s_) EndNow(&why);
  }
  // Waits out the hold time, then ends the fault.
  bool Finish(std::string* why) {
    while (!ended_ && Since(t_fault_) < hold_s_) std::this_thread::sleep_for(20ms);  // the fault's own duration
    return EndNow(why);
  }
  bool EndNow(std::string* why) {
    if (!injected_ || ended_) return true;
    ended_ = true;
    t_end_ = dds::Clock::now();
    if (fault_ == Fault::kHang) return ::kill(pid_, SIGCONT) == 0 || (*why = "SIGCONT failed", false);
    return link_->SetFarLink(true, why);
  }
  dds::Clock::time_point t_fault() const { return t_fault_; }
  dds::Clock::time_point t_end() const { return t_end_; }

 private:
  Rig& rig_;
  std::string service_;
  Fault fault_;
  NetnsLink* link_;
  double hold_s_;
  pid_t pid_ = -1;
  bool injected_ = false, ended_ = false;
  dds::Clock::time_point t_fault_, t_end_;
};

// Waits for the run's end while the fault lasts; the reply or the client's error.
// `health_lost_s`: when the bench's own health monitor saw the service lost.
Result<msg::SupervisorReply> WaitRunEnd(Rig& rig, uint64_t id, Injector& inj, double timeout_s, FaultRow* row) {
  while (Since(inj.t_fault()) < timeout_s) {
    inj.Poll();
    if (!row->health_lost_s && !rig.health().IsHealthy(row->service)) row->health_lost_s = Since(inj.t_fault());
    auto r = rig.WaitFinal(id, 100ms);
    if (r.ok() || r.status().code() != StatusCode::kTimeout) return r;
  }
  return Timeout("no end of the run within " + std::to_string(timeout_s) + " s of the fault");
}

// A service other than the supervisor: the supervisor's reply names it and
// states the halt (from its first stage state after the stop).
void DetectByReply(Rig& rig, uint64_t id, Injector& inj, const FaultRowOptions& o, FaultRow* row) {
  auto r = WaitRunEnd(rig, id, inj, o.detect_timeout_s, row);
  const double reply_s = Since(inj.t_fault());
  row->message = r.ok() ? r->status().message() : r.status().ToString();
  if (!r.ok()) return;
  row->named = row->message.find("'" + row->service + "'") != std::string::npos;
  row->stage_halted_s = HaltFromReply(row->message);
  const bool stop_unseen = row->message.find("no stage state after it") != std::string::npos;
  if (row->stage_halted_s) {
    row->halted_from = "the supervisor's reply: its first stage state after the stop";
    row->detected_s = std::max(0.0, reply_s - *row->stage_halted_s);
  } else if (stop_unseen) {
    row->halted_from = "not measured: no stage state reached the supervisor after its stop (the stage is the lost service)";
    row->detected_s = std::max(0.0, reply_s - kSupervisorStopWaitS);
  } else {
    row->detected_s = reply_s;
  }
}

// The supervisor itself: its client names it; the stage's rest is read by
// the bench (the stage stops on its commander's loss or its watchdog).
void DetectByClient(Rig& rig, uint64_t id, Injector& inj, const FaultRowOptions& o, FaultRow* row) {
  auto r = WaitRunEnd(rig, id, inj, o.detect_timeout_s, row);
  const auto t_detect = dds::Clock::now();
  if (r.ok()) {
    row->message = "the run ended before its client saw the supervisor lost: " + r->status().message();
    return;
  }
  row->message = r.status().message();
  row->named = row->message.find("supervisor") != std::string::npos && r.status().code() == StatusCode::kFailed;
  if (!row->named) return;
  row->detected_s = std::chrono::duration<double>(t_detect - inj.t_fault()).count();
  row->stage_halted_s = rig.StageRestAfter(t_detect, 10000ms);
  row->halted_from = row->stage_halted_s ? "the bench's stage state reader: first state after the detection at rest"
                                         : "no stage state at rest within 10 s of the detection";
}

// What the bench's health monitor last knew of `service`.
std::string HealthText(Rig& rig, const std::string& service) {
  const auto snap = rig.health().Snapshot();
  const auto it = snap.find(service);
  if (it == snap.end()) return "never seen";
  const dds::ServiceHealth& h = it->second;
  return std::string(h.alive ? "alive" : "not alive") + ", " + dds::ToString(h.last.lifecycle()) + ", " +
         dds::ToString(h.last.level()) + (h.last.message().empty() ? "" : ": " + h.last.message());
}

// After a hang or partition of the supervisor its old run may still be in
// progress: abort it and wait for its end.
void EndOldRun(Rig& rig, uint64_t id) {
  msg::SupervisorRequest abort;
  abort.kind(msg::SUP_ABORT);
  try {
    (void)rig.supervisor().Call(abort, 10s);
  } catch (const std::runtime_error&) {
  }
  (void)rig.WaitFinal(id, 60s);
}

// Restart (kill) or wait for the service to be healthy again; then, without
// restarting anything else, a new run must converge.
void Recover(Rig& rig, uint64_t id, Injector& inj, const FaultRowOptions& o, bool continuous, FaultRow* row,
             const std::vector<int>& pids_before) {
  std::string why;
  if (!inj.Finish(&why)) {
    row->recovery = "cannot end the fault: " + why;
    return;
  }
  const auto t0 = dds::Clock::now();
  if (row->fault == Fault::kKill) {
    if (Status s = rig.StartService(row->service); !s.ok()) {
      row->recovery = "restart: " + s.message();
      return;
    }
  } else if (!rig.health().WaitHealthy(row->service, Ms(static_cast<int64_t>(o.recover_timeout_s * 1000)))) {
    row->recovery = row->service + " not healthy within " + std::to_string(o.recover_timeout_s) +
                    " s of the end of the fault (" + HealthText(rig, row->service) + ")";
    return;
  }
  row->healthy_again_s = Since(t0);
  const std::vector<int> pids = rig.Pids();
  for (size_t i = 0; i < pids.size(); ++i)
    if (PipelineServices()[i] != row->service && pids[i] != pids_before[i]) row->others_restarted = true;
  if (row->service == "supervisor" && row->fault != Fault::kKill) EndOldRun(rig, id);
  // A restarted supervisor has no goal: it needs a new teach. A restarted
  // servo is not taught again: the supervisor sends it the taught desired
  // image itself at the next run (Teacher::EnsureServoHasGoal), which the
  // servo kill rows prove.
  row->reteach = row->fault == Fault::kKill && row->service == "supervisor";
  if (row->reteach) {
    if (Status s = rig.Teach(240s); !s.ok()) {
      row->recovery = s.message();
      return;
    }
  }
  // The recovery run in step mode whatever the faulted run's mode: a
  // continuous run sometimes diverges under load on its own (soak: 5 of ~98
  // at load 8-17, no step run failed), which says nothing of the recovery.
  (void)continuous;
  Status s = rig.PositionConverges(kRecoveryOffset, false, std::chrono::seconds(static_cast<int64_t>(o.run_timeout_s)));
  row->recovered = s.ok() && !row->others_restarted;
  if (!s.ok()) row->recovery = s.message();
}

}  // namespace

const char* ToString(Fault f) {
  switch (f) {
    case Fault::kKill: return "kill";
    case Fault::kHang: return "hang";
    case Fault::kPartition: return "partition";
  }
  return "?";
}

Result<Fault> ParseFault(const std::string& s) {
  for (Fault f : {Fault::kKill, Fault::kHang, Fault::kPartition})
    if (s == ToString(f)) return f;
  return InvalidInput("unknown fault '" + s + "' (kill, hang, partition)");
}

bool FaultRowOptions::IsValid(std::string* why) const {
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v > lo && v <= hi; };
  std::string w;
  if (!in(hang_s, 0, 60)) w = "hang_s must be in (0, 60]";
  else if (!in(partition_s, 0, 60)) w = "partition_s must be in (0, 60]";
  else if (!in(detect_timeout_s, 0, 600)) w = "detect_timeout_s must be in (0, 600]";
  else if (!in(recover_timeout_s, 0, 600)) w = "recover_timeout_s must be in (0, 600]";
  else if (!in(run_timeout_s, 0, 3600)) w = "run_timeout_s must be in (0, 3600]";
  if (why) *why = w;
  return w.empty();
}

std::optional<double> HaltFromReply(const std::string& message) {
  const std::string key = "stage stopped in ";
  const auto at = message.find(key);
  if (at == std::string::npos) return std::nullopt;
  char* end = nullptr;
  const double ms = std::strtod(message.c_str() + at + key.size(), &end);
  if (end == message.c_str() + at + key.size() || std::string(end).rfind(" ms", 0) != 0 || !(ms >= 0)) return std::nullopt;
  return ms / 1000;
}

FaultRow RunFaultRow(Rig& rig, const std::string& service, Fault fault, bool continuous, const FaultRowOptions& o,
                     NetnsLink* link) {
  FaultRow row;
  row.service = service;
  row.fault = fault;
  row.mode = continuous ? "continuous" : "step";
  const std::vector<int> pids_before = rig.Pids();
  // The start offset is relative to where the stage is: from the taught pose,
  // whatever the row before left (a stopped run leaves the stage mid-way).
  if (Status s = rig.ResetStage(60s); !s.ok()) {
    row.why_not = s.message();
    return row;
  }
  auto id = rig.StartPosition(kFaultOffset, continuous);
  if (!id.ok()) {
    row.why_not = id.status().message();
    return row;
  }
  if (!rig.WaitIteration(2, 180s)) {
    auto end = rig.WaitFinal(*id, 1000ms);  // a run that ended before the fault could come
    row.why_not = "the run did not reach iteration 2 in 180 s" +
                  (end.ok() ? ": it ended with " + end->status().message() : std::string());
    return row;
  }
  Injector inj(rig, service, fault, link, fault == Fault::kHang ? o.hang_s : o.partition_s);
  if (Status s = inj.Inject(); !s.ok()) {
    row.why_not = s.message();
    return row;
  }
  row.measured = true;
  if (service == "supervisor") DetectByClient(rig, *id, inj, o, &row);
  else DetectByReply(rig, *id, inj, o, &row);
  Recover(rig, *id, inj, o, continuous, &row, pids_before);
  return row;
}

nlohmann::json FaultRow::Json() const {
  auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  nlohmann::json j{{"service", service}, {"fault", ToString(fault)}, {"mode", mode}, {"measured", measured},
                   {"detected_s", opt(detected_s)}, {"stage_halted_s", opt(stage_halted_s)}, {"named", named},
                   {"recovered", recovered}, {"healthy_again_s", opt(healthy_again_s)}, {"health_lost_s", opt(health_lost_s)},
                   {"others_restarted", others_restarted}, {"reteach", reteach}, {"message", message}};
  if (!halted_from.empty()) j["halted_from"] = halted_from;
  if (!why_not.empty()) j["why_not"] = why_not;
  if (!recovery.empty()) j["recovery"] = recovery;
  return j;
}

}  // namespace semvs::bench_faults
