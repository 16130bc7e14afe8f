#pragma once
// semvs-tracker's options (docs/tracker.md, generated from the table).
#include "semvs/common/option_table.h"

namespace semvs::tracker {

struct ServiceOptions {
  int pyramid_levels = 3;
  double min_quality = 0.35;
  double tilt_prior_std_deg = 3.0;
  double nominal_wd_mm = 10.0;  // reference depth of the template plane
  bool use_dfd_depth = true;    // fuse the dfd service's depth of the same frame
};

const OptionTable<ServiceOptions>& ServiceOptionTable();

}  // namespace semvs::tracker
