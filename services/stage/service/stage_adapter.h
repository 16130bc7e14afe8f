#pragma once
// The stage service adapter, reusable with any StageBackend: it serves the
// stage topics of docs/stage.md (state, command request/reply, stop, health as
// service "stage"), runs the service-side second watchdog and the
// commander-lost watch, and stops the backend on every exit path. semvs-stage
// runs it with the simulator; a hardware bridge runs it with its own backend,
// so nothing downstream can tell the two apart.
//
//   int main(int argc, char** argv) {
//     StageBackendSpec spec{"gcs", "gcs", "semvs-bridge-hexapod",
//                           [](const YAML::Node& n, double now_s) { return MakeMyBackend(n, now_s); }};
//     return dds::ServiceMain(argc, argv, "stage", "...", [&] { return MakeStageService(spec); });
//   }
//
// Config keys: rate_hz, device_id, backend (must equal spec.name),
// watchdog_grace_s, and the backend's own section (spec.section).
#include <functional>
#include <memory>
#include <string>

#include <yaml-cpp/yaml.h>

#include "semvs/dds/service.h"
#include "semvs/stage/backend.h"

namespace semvs::stage {

struct StageBackendSpec {
  std::string name;        // value of the `backend` option ("sim", "gcs")
  std::string section;     // YAML key of the backend's options ("sim", "gcs")
  std::string executable;  // for messages ("semvs-stage")
  // Builds the backend from its section (may be null: defaults) at `now_s`
  // (steady clock, s). Throws InputError for bad options (exit 2) and any
  // other exception when the backend cannot start (exit 3).
  std::function<std::unique_ptr<StageBackend>(const YAML::Node& section, double now_s)> make;
};

std::unique_ptr<dds::ManagedService> MakeStageService(StageBackendSpec spec);

}  // namespace semvs::stage
