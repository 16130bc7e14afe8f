#pragma once
// The stage adapter's own options (docs/stage.md, generated from the table);
// the backend's options live under its section (`sim`, `gcs`).
#include <cstdint>
#include <string>

#include "semvs/common/option_table.h"

namespace semvs::stage {

struct AdapterOptions {
  double rate_hz = 100;            // state publication rate
  uint32_t device_id = 0;          // key of the state and stop topics
  std::string backend;             // must name the backend built into this executable
  double watchdog_grace_s = 0.05;  // second watchdog: stop if the backend's did not
};

// The table for an executable with backend `name` whose options are under
// `section` (the section itself is read by the backend).
OptionTable<AdapterOptions> AdapterOptionTable(const std::string& name, const std::string& section,
                                               const std::string& executable);

}  // namespace semvs::stage
