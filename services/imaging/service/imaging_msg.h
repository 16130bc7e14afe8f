#pragma once
// Column state / command conversions between the simulator core and the IDL
// (the one place where they meet), shared by semvs-imaging and `semvs imaging`.
#include <string>

#include "semvs/common/status.h"
#include "semvs/dds/types.h"
#include "semvs/imaging/column_control.h"
#include "semvs/imaging/sim.h"

namespace semvs::imaging {

msg::ColumnState ToMsg(const sim::ColumnState& c, double pixel_size_um, bool streaming,
                       const std::string& backend, uint64_t seq);
// Column command kind → core setting; SET_STREAMING has none (service-level).
// Unknown kinds → kInvalidInput.
Result<sim::ColumnSetting> SettingOf(msg::ColumnCommandKind kind);
std::string StateToText(const msg::ColumnState& s);
std::string StateToJson(const msg::ColumnState& s);

}  // namespace semvs::imaging
