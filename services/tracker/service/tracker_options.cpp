#include "tracker_options.h"

namespace semvs {
namespace tracker {

const OptionTable<ServiceOptions>& ServiceOptionTable() {
  using O = ServiceOptions;
  static const auto table =
      OptionTable<O>("tracker config")
          .Add("pyramid_levels", &O::pyramid_levels, InRange(1, 5), "levels of the coarse-to-fine image pyramid")
          .Add("min_quality", &O::min_quality, ClosedOpen(-1, 1),
               "ZNCC below which the target is reported lost")
          .Add("tilt_prior_std_deg", &O::tilt_prior_std_deg, Above(0),
               "prior std of the template plane's tilt in the pose estimate (deg)")
          .Add("nominal_wd_mm", &O::nominal_wd_mm, Above(0), "reference depth of the template plane (mm)")
          .Add("use_dfd_depth", &O::use_dfd_depth, "fuse the dfd service's depth of the same frame");
  return table;
}

}  // namespace tracker

OptionDoc OptionDocOf_tracker() { return {"tracker", "docs/tracker.md", tracker::ServiceOptionTable().Markdown()}; }

}  // namespace semvs
