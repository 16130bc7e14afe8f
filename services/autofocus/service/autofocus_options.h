#pragma once
// semvs-autofocus's options (docs/autofocus.md, generated from the table).
#include <string>

#include "semvs/common/option_table.h"

namespace semvs::autofocus {

struct ServiceOptions {
  std::string method = "closed-loop";  // when the request leaves it empty
  double depth_of_field_um = 0;        // > 0: a lab-measured DoF; 0: learned (dfd model or own sweep)
  int learn_frames_per_pass = 13;      // own WD sweep when no optics are known (optics_sweep.h)
  double default_range_mm = 1.0;       // ± around the current WD when the request gives none
  double hysteresis_um = 0;            // > 0: a lab-measured lens hysteresis (full width); 0: learned by the own sweep
  int max_images = 60;
  int frame_timeout_ms = 10000;
  int command_timeout_ms = 5000;
};

const OptionTable<ServiceOptions>& ServiceOptionTable();

}  // namespace semvs::autofocus
