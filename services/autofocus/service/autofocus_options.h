#pragma once
// semvs-autofocus's options (docs/autofocus.md, generated from the table).
#include <string>

#include "semvs/common/option_table.h"

namespace semvs::autofocus {

struct ServiceOptions {
  std::string method = "closed-loop";  // when the request leaves it empty
  double aperture_radius_um = 90;      // α = R_a / W for the DoF (eq. 1.2)
  double depth_of_field_um = 0;        // > 0 overrides the computed DoF
  double default_range_mm = 1.0;       // ± around the current WD when the request gives none
  double hysteresis_um = 0;            // lens hysteresis of the column (full width)
  int max_images = 60;
  int frame_timeout_ms = 10000;
  int command_timeout_ms = 5000;
};

const OptionTable<ServiceOptions>& ServiceOptionTable();

}  // namespace semvs::autofocus
