#pragma once
// The supervisor's mission state machine (DDS-free, pure):
//   idle → bring-up → autofocus → teach → move-to-start → position → done
// with abort (operator) from every active phase and fault (a required service
// gone, a stage refusal, a timeout) from every phase; both end with the stage
// stopped. The adapter executes each phase's actions; this decides order.
#include <string>

#include "semvs/common/status.h"

namespace semvs::supervisor {

enum class Phase { kIdle, kBringUp, kAutofocus, kTeach, kMoveToStart, kPosition, kDone, kAborted, kFault };
enum class Event { kStart, kPhaseDone, kAbort, kFault, kReset };

const char* ToString(Phase p);
const char* ToString(Event e);
// Whether the stage must be commanded to stop on entering `p`.
bool StopsStage(Phase p);
bool IsTerminal(Phase p);

// Next phase for `e` in `p`, or a refusal (e.g. start while running).
Result<Phase> NextPhase(Phase p, Event e, bool skip_autofocus = false);

}  // namespace semvs::supervisor
