// The hexapod bridge's option tables for tests/options (docs/bridge-hexapod.md).
#include "semvs/bridges/gcs_hexapod.h"
#include "stage_options.h"

namespace semvs {
OptionDoc OptionDocOf_bridge_hexapod() {
  return {"bridge-hexapod", "docs/bridge-hexapod.md",
          stage::AdapterOptionTable("gcs", "gcs", "semvs-bridge-hexapod").Markdown({.backend = "gcs"}) +
              bridges::GcsHexapodOptionTable().Markdown(bridges::DefaultGcsHexapodOptions(), "gcs.", false)};
}
}  // namespace semvs
