#include "calibration_options.h"

#include "semvs/calibration/model.h"

namespace semvs {
namespace calibration {

const OptionTable<ServiceOptions>& ServiceOptionTable() {
  using O = ServiceOptions;
  static const auto table =
      OptionTable<O>("calibration config")
          .Add("backend", &O::backend, OneOf{{"topics", "sim"}},
               "`topics`: drive semvs-stage and grab from semvs-imaging; `sim`: the embedded simulator in-process "
               "(`--backend` overrides)")
          .Add("rig_scenario", &O::rig_scenario, "a scenario name or .yaml path", {},
               "the rig layout, and the sim backend's scene (refused at start when it does not load)")
          .Add("store", &O::store, "a file path or empty", {},
               "result file; empty: $HOME/.local/state/semvs/calibration.json (`--store` overrides)")
          .Add("views", &O::views, InRange(3, 12), "poses of the §2.6 pose set")
          .Add("model", &O::model, "parallel | perspective",
               [](const std::string& m) {
                 auto p = ParseProjectionModel(m);
                 return p.ok() ? std::string() : "model: " + p.status().message();
               },
               "projection model calibrated")
          .Add("distortion", &O::distortion, "none or a comma list of radial, skew, spiral",
               [](const std::string& d) {
                 auto t = DistortionTerms::Parse(d);
                 return t.ok() ? std::string() : "distortion: " + t.status().message();
               },
               "distortion terms estimated (the others held at 0)")
          .Add("move_timeout_s", &O::move_timeout_s, Seconds(), "per stage move (s)")
          .Add("grab_timeout_s", &O::grab_timeout_s, Seconds(), "per grabbed frame (s)")
          .Add("magnification", &O::magnification, AtLeast(0), "sim backend: magnification; 0: the scenario's")
          .Add("rz_span_deg", &O::rz_span_deg, OpenClosed(0, 40), "rotations about z in [0, span] (deg)")
          .Add("hand_eye_store", &O::hand_eye_store, "a file path or empty", {},
               "hand-eye result file; empty: `store` with .hand_eye.json")
          .Add("hand_eye_scenario", &O::hand_eye_scenario, "a scenario name or .yaml path, or empty", {},
               "hand-eye, sim backend: the scene; empty: rig_scenario")
          .Add("hand_eye_xy_move_px", &O::hand_eye_xy_move_px, OpenClosed(0, 150),
               "hand-eye: length of the x/y moves (px of image motion)")
          .Add("hand_eye_z_move_px", &O::hand_eye_z_move_px, OpenClosed(0, 400),
               "hand-eye: length of the z moves (px of image motion)");
  return table;
}

bool ServiceOptions::IsValid(std::string* why) const { return ServiceOptionTable().Validate(*this, why); }

}  // namespace calibration

OptionDoc OptionDocOf_calibration() {
  return {"calibration", "docs/calibration.md", calibration::ServiceOptionTable().Markdown()};
}

}  // namespace semvs
