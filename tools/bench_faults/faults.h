#pragma once
// `semvs bench faults` (issue 19 item 7, docs/reliability.md): for each
// service of the pipeline × fault {kill, hang, partition} × mode {step,
// continuous}, a positioning run is started, the fault injected mid-run, and
// the row says how fast the supervisor (or, for the supervisor itself, its
// client) named the lost service, how fast the stage was at rest after that,
// and whether the service came back healthy and a new run converged without
// restarting anything else.
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "rig.h"

namespace semvs::bench_faults {

enum class Fault { kKill, kHang, kPartition };
const char* ToString(Fault f);
Result<Fault> ParseFault(const std::string& s);

struct FaultRowOptions {
  double hang_s = 5;         // SIGSTOP → SIGCONT
  double partition_s = 5;    // link down → up
  double detect_timeout_s = 30;
  double recover_timeout_s = 60;   // the service healthy again
  double run_timeout_s = 400;      // the recovery run to its end
  bool IsValid(std::string* why) const;
};

struct FaultRow {
  std::string service, mode;
  Fault fault = Fault::kKill;
  bool measured = false;            // false: why_not says why
  std::string why_not;
  std::optional<double> detected_s;      // fault injected → named
  std::optional<double> stage_halted_s;  // detection → a stage state after it at rest
  std::string halted_from;               // where stage_halted_s comes from
  bool named = false;
  bool recovered = false;
  std::optional<double> health_lost_s;    // fault → the bench's own health monitor saw it lost
  std::optional<double> healthy_again_s;  // restart / resume / heal → healthy
  bool others_restarted = false;
  bool reteach = false;                   // the recovery taught again (a restarted supervisor / servo)
  std::string message;                    // the reply or the client's error
  std::string recovery;                   // why not recovered, when not
  nlohmann::json Json() const;
};

// One row on a started, taught rig. The far service of a partition row must
// be the rig's far service.
FaultRow RunFaultRow(Rig& rig, const std::string& service, Fault fault, bool continuous, const FaultRowOptions& o,
                     NetnsLink* link);

// The halt time the supervisor's reply states ("stage stopped in X ms"), s.
std::optional<double> HaltFromReply(const std::string& message);

}  // namespace semvs::bench_faults
