#include "autofocus_options.h"

namespace semvs {
namespace autofocus {

const OptionTable<ServiceOptions>& ServiceOptionTable() {
  using O = ServiceOptions;
  static const auto table =
      OptionTable<O>("autofocus config")
          .Add("method", &O::method, OneOf{{"closed-loop", "search", "brent", "model"}},
               "method when a request names none (docs: Methods)")
          .Add("aperture_radius_um", &O::aperture_radius_um, Above(0),
               "objective aperture radius R_a: α = R_a / W sets the depth of field (eq. 1.2)")
          .Add("depth_of_field_um", &O::depth_of_field_um, AtLeast(0), "depth of field; 0: computed from the aperture")
          .Add("default_range_mm", &O::default_range_mm, Above(0),
               "± WD range around the current WD when a request gives none")
          .Add("hysteresis_um", &O::hysteresis_um, AtLeast(0), "lens hysteresis of the column (full width)")
          .Add("max_images", &O::max_images, InRange(3, 100000), "frames a run may take before it gives up")
          .Add("frame_timeout_ms", &O::frame_timeout_ms, InRange(10, 3600000), "wait for one frame")
          .Add("command_timeout_ms", &O::command_timeout_ms, InRange(10, 3600000),
               "wait for the column's reply to a WD command");
  return table;
}

}  // namespace autofocus

OptionDoc OptionDocOf_autofocus() {
  return {"autofocus", "docs/autofocus.md", autofocus::ServiceOptionTable().Markdown()};
}

}  // namespace semvs
