#pragma once
// The JSON form of a pose error that every supervisor command prints
// (x_um, y_um, z_um, rx_deg, ry_deg, rz_deg).
#include <nlohmann/json.hpp>

#include "semvs/common/pose.h"

namespace semvs::supervisor {

inline nlohmann::json PoseJson(const Pose6& p) {
  return {{"x_um", p.x_um},
          {"y_um", p.y_um},
          {"z_um", p.z_um},
          {"rx_deg", p.rx_rad * kRadToDeg},
          {"ry_deg", p.ry_rad * kRadToDeg},
          {"rz_deg", p.rz_rad * kRadToDeg}};
}

}  // namespace semvs::supervisor
