#include "stage_options.h"

#include "semvs/stage/types.h"

namespace semvs {
namespace stage {

OptionTable<AdapterOptions> AdapterOptionTable(const std::string& name, const std::string& section,
                                               const std::string& executable) {
  using O = AdapterOptions;
  return OptionTable<O>("stage config")
      .Add("rate_hz", &O::rate_hz, InRange(1, 1000), "state publication rate (Hz)")
      .Add("device_id", &O::device_id, AnyNumber(), "key of the state and stop topics")
      .Add("backend", &O::backend, name,
           [name, executable](const std::string& b) {
             return b.empty() || b == name ? std::string()
                                           : "backend '" + b + "' is not built into " + executable + " (only '" +
                                                 name + "'; a bridge is its own process)";
           },
           "the backend built into this executable")
      .Add("watchdog_grace_s", &O::watchdog_grace_s, InRange(0, 1),
           "second watchdog: the adapter stops the backend this long after a velocity's timeout if it has not")
      .AddCustom(section.c_str(), "mapping", "the " + name + " backend's options (below)", [](const YAML::Node&, O*) {},
                 [](const O&) { return std::string(); });
}

}  // namespace stage

OptionDoc OptionDocOf_stage() {
  return {"stage", "docs/stage.md",
          stage::AdapterOptionTable("sim", "sim", "semvs-stage").Markdown({.backend = "sim"}) +
              stage::StageOptionTable().Markdown(stage::StageOptions{}, "sim.", false)};
}

}  // namespace semvs
