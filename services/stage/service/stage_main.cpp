// semvs-stage: the stage service with the simulated hexapod (backend "sim").
// The adapter is stage_adapter.h; topics and semantics: docs/stage.md.
#include "semvs/stage/backend.h"
#include "stage_adapter.h"
#include "stage_options.h"

int main(int argc, char** argv) {
  using namespace semvs::stage;
  const StageBackendSpec spec{"sim", "sim", "semvs-stage", [](const YAML::Node& section, double now_s) {
                                return std::unique_ptr<StageBackend>(
                                    std::make_unique<SimStage>(ReadStageOptions(section), now_s));
                              }};
  return semvs::dds::ServiceMain(argc, argv, "stage", "6-DoF hexapod stage service (sim backend)",
                                 [&] { return MakeStageService(spec); },
                                 AdapterOptionTable("sim", "sim", "semvs-stage").Help({.backend = "sim"}) +
                                     StageOptionTable().Help(StageOptions{}, "sim.", false));
}
