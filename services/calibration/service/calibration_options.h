#pragma once
// semvs-calibration's options (docs/calibration.md, generated from the table).
#include <string>

#include "semvs/common/option_table.h"

namespace semvs::calibration {

struct ServiceOptions {
  std::string backend = "topics";          // topics | sim
  std::string rig_scenario = "calibration-rig";  // rig layout (and the sim backend's scene)
  std::string store = "";                  // result file; "" = $HOME/.local/state/semvs/calibration.json
  int views = 8;
  std::string model = "parallel";
  std::string distortion = "none";
  double move_timeout_s = 30;
  double grab_timeout_s = 20;
  double magnification = 0;                // sim backend: 0 = the scenario's
  double rz_span_deg = 15;                 // rotations about z in [0, span]: the hexapod's θz travel
  // Hand-eye: result file ("" = `store` with .hand_eye.json), the sim
  // backend's scene ("" = rig_scenario) and the move lengths.
  std::string hand_eye_store = "";
  std::string hand_eye_scenario = "";
  double hand_eye_xy_move_px = 80;
  double hand_eye_z_move_px = 80;

  bool IsValid(std::string* why) const;  // every field (ServiceOptionTable().Validate)
};

const OptionTable<ServiceOptions>& ServiceOptionTable();

}  // namespace semvs::calibration
