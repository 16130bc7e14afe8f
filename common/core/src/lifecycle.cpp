#include "semvs/common/lifecycle.h"

namespace semvs {

const char* ToString(LifecycleState s) {
  switch (s) {
    case LifecycleState::kUnconfigured: return "unconfigured";
    case LifecycleState::kInactive: return "inactive";
    case LifecycleState::kActive: return "active";
    case LifecycleState::kFinalized: return "finalized";
  }
  return "?";
}

const char* ToString(Transition t) {
  switch (t) {
    case Transition::kConfigure: return "configure";
    case Transition::kActivate: return "activate";
    case Transition::kDeactivate: return "deactivate";
    case Transition::kShutdown: return "shutdown";
  }
  return "?";
}

Result<LifecycleState> Next(LifecycleState s, Transition t) {
  using S = LifecycleState;
  if (s == S::kFinalized) return Refused(std::string("cannot ") + ToString(t) + ": service is finalized");
  switch (t) {
    case Transition::kConfigure:
      if (s == S::kUnconfigured) return S::kInactive;
      break;
    case Transition::kActivate:
      if (s == S::kInactive) return S::kActive;
      break;
    case Transition::kDeactivate:
      if (s == S::kActive) return S::kInactive;
      break;
    case Transition::kShutdown:
      return S::kFinalized;
  }
  return Refused(std::string("cannot ") + ToString(t) + " from state " + ToString(s));
}

}  // namespace semvs
