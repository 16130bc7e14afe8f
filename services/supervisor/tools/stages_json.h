#pragma once
// JSON pieces shared by `semvs position-sim` and `semvs bench position`.
#include <nlohmann/json.hpp>

#include <vector>

#include "sim/sim_position.h"

namespace semvs::supervisor {

// The law's stage sequence: [{"stage": name, "from": first iteration}, ...].
inline nlohmann::json StagesJson(const std::vector<StageVisit>& stages) {
  nlohmann::json j = nlohmann::json::array();
  for (const StageVisit& v : stages) j.push_back({{"stage", ToString(v.stage)}, {"from", v.first_iteration}});
  return j;
}

// Where the run's optics came from and what they were (learned, with 1-σ).
inline nlohmann::json OpticsJson(const SimPositionResult& r) {
  return {{"source", r.optics_source},
          {"depth_of_field_um", r.depth_of_field_um},
          {"depth_of_field_std_um", r.depth_of_field_std_um},
          {"aperture_radius_um", r.aperture_radius_um},
          {"aperture_radius_std_um", r.aperture_radius_std_um}};
}

}  // namespace semvs::supervisor
