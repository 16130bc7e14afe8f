#include "imaging_options.h"

namespace semvs {
namespace imaging {

const OptionTable<ServiceOptions>& ServiceOptionTable() {
  using O = ServiceOptions;
  static const auto table =
      OptionTable<O>("imaging config")
          .Add("backend", &O::backend, "sim | files",
               [](const std::string& b) {
                 return b == "sim" || b == "files"
                            ? std::string()
                            : "backend '" + b +
                                  "' is not built into semvs-imaging ('sim' or 'files'; cameras: semvs-bridge-camera)";
               },
               "`sim` (the simulator) or `files` (recorded images, below; `--backend files --files DIR`); a camera is `semvs-bridge-camera` (docs/bridges.md)")
          .Add("scenario", &O::scenario, "a scenario name or .yaml path", {},
               "backend sim: the scenario rendered (deploy/scenarios/)")
          .Add("initial_pose", &O::initial_pose, OneOf{{"goal", "start"}}, "sample pose until a stage state arrives")
          .Add("follow_stage", &O::follow_stage, "take the sample pose from `rt/semvs/stage/state`")
          .Add("device_id", &O::device_id, AnyNumber(), "the stage device whose state is followed")
          .Add("streaming", &O::streaming, "start in stream mode")
          .Add("pacing", &O::pacing, OneOf{{"fast", "realtime"}}, "`fast`: publish as soon as rendered; `realtime`: a frame is published one frame time (dwell × pixels × averaging + flyback) after its scan start")
          .Add("stream_max_hz", &O::stream_max_hz, OpenClosed(0, 1000), "fast pacing: cap of the stream rate (Hz)")
          .Add("publish_image_raw", &O::publish_image_raw, "mirror frames on `rt/semvs/imaging/image_raw` (sensor_msgs layout)")
          .Add("max_grab_count", &O::max_grab_count, InRange(1, 1e9), "frames one grab request may ask for")
          .Add("seed", &O::seed, AnyNumber(), "noise seed; 0: the scenario's")
          .Section("files", &O::files, &RecordingOptionTable(), [](const O& o) { return o.backend == "files"; },
                   "backend files: the recording");
  return table;
}

}  // namespace imaging

OptionDoc OptionDocOf_imaging() { return {"imaging", "docs/imaging.md", imaging::ServiceOptionTable().Markdown()}; }

}  // namespace semvs
