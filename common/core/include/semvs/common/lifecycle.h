#pragma once
// The lifecycle state machine of managed services, DDS-free and pure:
//   kUnconfigured --Configure--> kInactive --Activate--> kActive
//   kActive --Deactivate--> kInactive
//   any --Shutdown--> kFinalized
// A transition from the wrong state is refused with a reason; a failed
// transition leaves the state unchanged.
#include <string>

#include "semvs/common/status.h"

namespace semvs {

enum class LifecycleState { kUnconfigured, kInactive, kActive, kFinalized };
enum class Transition { kConfigure, kActivate, kDeactivate, kShutdown };

const char* ToString(LifecycleState s);
const char* ToString(Transition t);

// The state after `t` from `s`, or a refusal naming both.
Result<LifecycleState> Next(LifecycleState s, Transition t);

class Lifecycle {
 public:
  LifecycleState state() const { return state_; }
  // Applies `t` if allowed and `action` succeeds; returns the refusal otherwise.
  template <typename Action>
  Status Apply(Transition t, Action&& action) {
    Result<LifecycleState> next = Next(state_, t);
    if (!next.ok()) return next.status();
    Status s = action();
    if (s.ok()) state_ = *next;
    return s;
  }

 private:
  LifecycleState state_ = LifecycleState::kUnconfigured;
};

}  // namespace semvs
