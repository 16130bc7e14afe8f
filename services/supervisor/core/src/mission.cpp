#include "semvs/supervisor/mission.h"

namespace semvs::supervisor {

const char* ToString(Phase p) {
  switch (p) {
    case Phase::kIdle: return "idle";
    case Phase::kBringUp: return "bring-up";
    case Phase::kAutofocus: return "autofocus";
    case Phase::kTeach: return "teach";
    case Phase::kMoveToStart: return "move-to-start";
    case Phase::kPosition: return "position";
    case Phase::kDone: return "done";
    case Phase::kAborted: return "aborted";
    case Phase::kFault: return "fault";
  }
  return "?";
}

const char* ToString(Event e) {
  switch (e) {
    case Event::kStart: return "start";
    case Event::kPhaseDone: return "phase-done";
    case Event::kAbort: return "abort";
    case Event::kFault: return "fault";
    case Event::kReset: return "reset";
  }
  return "?";
}

bool StopsStage(Phase p) { return p == Phase::kAborted || p == Phase::kFault || p == Phase::kDone; }
bool IsTerminal(Phase p) { return p == Phase::kDone || p == Phase::kAborted || p == Phase::kFault; }

Result<Phase> NextPhase(Phase p, Event e, bool skip_autofocus) {
  const auto refuse = [&] {
    return Result<Phase>(Refused(std::string("event ") + ToString(e) + " is not allowed in phase " + ToString(p)));
  };
  if (e == Event::kFault) return p == Phase::kIdle ? refuse() : Result<Phase>(Phase::kFault);
  if (e == Event::kAbort) return (p == Phase::kIdle || IsTerminal(p)) ? refuse() : Result<Phase>(Phase::kAborted);
  if (e == Event::kReset) return IsTerminal(p) ? Result<Phase>(Phase::kIdle) : refuse();
  if (e == Event::kStart) return p == Phase::kIdle ? Result<Phase>(Phase::kBringUp) : refuse();
  // kPhaseDone: the declared order.
  switch (p) {
    case Phase::kBringUp: return skip_autofocus ? Phase::kTeach : Phase::kAutofocus;
    case Phase::kAutofocus: return Phase::kTeach;
    case Phase::kTeach: return Phase::kMoveToStart;
    case Phase::kMoveToStart: return Phase::kPosition;
    case Phase::kPosition: return Phase::kDone;
    default: return refuse();
  }
}

}  // namespace semvs::supervisor
