// The camera bridge's option table for tests/options (docs/bridges.md).
#include "semvs/bridges/camera/options.h"

namespace semvs {
OptionDoc OptionDocOf_bridge_camera() {
  return {"bridge-camera", "docs/bridges.md", bridges::camera::BridgeOptionTable().Markdown()};
}
}  // namespace semvs
