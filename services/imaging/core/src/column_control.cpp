#include "semvs/imaging/column_control.h"

#include <cmath>
#include <sstream>

namespace semvs::sim {

const char* ToString(ColumnSetting s) {
  switch (s) {
    case ColumnSetting::kWorkingDistance: return "working_distance_mm";
    case ColumnSetting::kMagnification: return "magnification";
    case ColumnSetting::kDwellTime: return "dwell_time_us";
    case ColumnSetting::kAveraging: return "frame_averaging";
  }
  return "?";
}

Result<ColumnState> ApplyColumnSetting(const ColumnState& state, ColumnSetting setting, double value) {
  std::ostringstream what;
  what << ToString(setting) << " = " << value << ": ";
  if (!std::isfinite(value)) return InvalidInput(what.str() + "not a finite number");
  ColumnState next = state;
  switch (setting) {
    case ColumnSetting::kWorkingDistance: next.working_distance_mm = value; break;
    case ColumnSetting::kMagnification: next.magnification = value; break;
    case ColumnSetting::kDwellTime: next.dwell_time_us = value; break;
    case ColumnSetting::kAveraging:
      if (value != std::floor(value) || value < 1 || value > 64)
        return InvalidInput(what.str() + "frame_averaging must be a whole number in [1, 64]");
      next.frame_averaging = static_cast<int>(value);
      break;
  }
  std::string why;
  if (!next.IsValid(&why)) return InvalidInput(what.str() + why);
  return next;
}

}  // namespace semvs::sim
