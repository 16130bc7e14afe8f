#include "autofocus_options.h"

namespace semvs {
namespace autofocus {

const OptionTable<ServiceOptions>& ServiceOptionTable() {
  using O = ServiceOptions;
  static const auto table =
      OptionTable<O>("autofocus config")
          .Add("method", &O::method, OneOf{{"closed-loop", "search", "brent", "model"}},
               "method when a request names none (docs: Methods)")
          .Add("depth_of_field_um", &O::depth_of_field_um, AtLeast(0),
               "a lab-measured depth of field; 0: learned (the dfd model's optics, else the service's own WD sweep)")
          .Add("learn_frames_per_pass", &O::learn_frames_per_pass, InRange(7, 101),
               "frames per pass of the own WD sweep (coarse up, fine up, fine down) that learns D and the hysteresis")
          .Add("default_range_mm", &O::default_range_mm, Above(0),
               "± WD range around the current WD when a request gives none")
          .Add("hysteresis_um", &O::hysteresis_um, AtLeast(0),
               "a lab-measured lens hysteresis (full width); 0: the one learned by the own WD sweep, if any")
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
