#pragma once
// Column commands of the imaging service, as a pure function: a command
// either yields a new valid column state or is refused with the reason, and
// the state the caller holds is never changed by a refused command.
#include <string>

#include "semvs/common/status.h"
#include "semvs/imaging/sim.h"

namespace semvs::sim {

enum class ColumnSetting { kWorkingDistance, kMagnification, kDwellTime, kAveraging };

const char* ToString(ColumnSetting s);

// Returns `state` with `setting` := `value` (mm, x, us, frames) when the
// result is valid (ColumnState::IsValid; averaging must be a whole number),
// else kInvalidInput naming the setting, the value and the valid range.
Result<ColumnState> ApplyColumnSetting(const ColumnState& state, ColumnSetting setting, double value);

}  // namespace semvs::sim
