#pragma once
// StageBackend: the small interface between the stage service and whatever
// moves the plate. The simulator (SimStage) is one implementation; a bridge to
// a real controller (e.g. SmarAct's SmarPod library) is another, and must keep
// the same contract (docs/stage.md, "Bridge contract"):
//  - Execute() validates and starts a command without blocking for the motion;
//    it returns ok (accepted) or a refusal with its reason, and a refused
//    command moves nothing. A bridge may refuse more (its controller's
//    workspace), never less than Validate() in motion.h.
//  - Stop() halts at once, whatever the state, and is never refused.
//  - Poll(now) brings the backend's state up to `now` and returns it with the
//    terminal events (done / aborted) of commands that ended since the last Poll.
//    The service calls it at its state rate (100 Hz by default).
//  - Velocity commands carry a timeout: a backend stops a velocity motion that
//    is not renewed in time, on its own (the service runs a second watchdog).
// Time is seconds on a monotonic clock chosen by the caller (the service passes
// steady_clock; tests pass whatever they like). Not thread-safe: the service
// calls a backend from one thread.
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "semvs/stage/motion.h"
#include "semvs/stage/types.h"

namespace semvs::stage {

struct StageReport {
  StageStatus status;
  std::vector<CommandEvent> events;
};

class StageBackend {
 public:
  virtual ~StageBackend() = default;
  virtual std::string Name() const = 0;
  virtual Status Execute(const Command& cmd, double now_s) = 0;
  virtual void Stop(const std::string& reason, double now_s) = 0;
  virtual StageReport Poll(double now_s) = 0;
};

// The simulated hexapod: the pure motion model of motion.h with a clock, a
// seeded repeatability generator and the time mode of StageOptions.
// Simulated time = now_s - start + (time skipped by kFast jumps).
class SimStage final : public StageBackend {
 public:
  // Throws InputError when the options are invalid.
  SimStage(const StageOptions& options, double now_s);

  std::string Name() const override { return "sim"; }
  Status Execute(const Command& cmd, double now_s) override;
  void Stop(const std::string& reason, double now_s) override;
  StageReport Poll(double now_s) override;

  // For tests and benchmarks: the full model state, and a fault injection.
  const MotionState& motion_state() const { return state_; }
  void InjectFaultForTest(const std::string& reason, double now_s);
  const StageOptions& options() const { return options_; }

 private:
  void AdvanceTo(double now_s);
  void SkipIfFast();
  Coords DrawLandingError();
  void Take(std::vector<CommandEvent>&& events);

  StageOptions options_;
  MotionState state_;
  double clock_offset_s_ = 0;  // simulated time - now_s
  std::mt19937_64 rng_;
  std::vector<CommandEvent> pending_events_;
};

}  // namespace semvs::stage
