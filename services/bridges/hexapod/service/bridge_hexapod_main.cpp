// semvs-bridge-hexapod: the stage service (same topics, same health name
// "stage") with a hexapod controller speaking PI GCS 2.0 over TCP as its
// backend. Options under `gcs:` (docs/bridge-hexapod.md); the adapter is the
// stage service's own (services/stage/service/stage_adapter.h).
#include "semvs/bridges/gcs_hexapod.h"
#include "stage_adapter.h"
#include "stage_options.h"

int main(int argc, char** argv) {
  using namespace semvs;
  const stage::StageBackendSpec spec{
      "gcs", "gcs", "semvs-bridge-hexapod", [](const YAML::Node& section, double now_s) {
        return std::unique_ptr<stage::StageBackend>(
            std::make_unique<bridges::GcsHexapod>(bridges::ReadGcsHexapodOptions(section), now_s));
      }};
  return semvs::dds::ServiceMain(argc, argv, "stage", "6-DoF stage service bridged to a PI GCS 2.0 hexapod controller (TCP)",
                          [&] { return stage::MakeStageService(spec); },
                          stage::AdapterOptionTable("gcs", "gcs", "semvs-bridge-hexapod").Help({.backend = "gcs"}) +
                              bridges::GcsHexapodOptionTable().Help(bridges::DefaultGcsHexapodOptions(), "gcs.", false));
}
