#pragma once
// The supervisor service's options, declared once (OptionTable): the same
// table rejects unknown or repeated keys, parses, validates, prints --help
// and generates the option block of docs/supervisor.md (tests/options).
#include <string>
#include <vector>

#include "report/retention.h"
#include "semvs/common/option_table.h"
#include "semvs/supervisor/hybrid.h"
#include "semvs/supervisor/position_loop.h"

namespace semvs::supervisor {

struct Options {
  std::vector<std::string> required{"stage", "imaging", "servo", "dfd"};
  Mode mode = Mode::kStep;
  std::string report_dir = "semvs-reports";
  ReportRetention retention;            // newest runs kept in report_dir (count, total size)
  std::string scenario;                 // a label for the report and the thesis figures
  // The column's optics (depth of field, eq. 1.2) for the G-peak and sweep
  // step sizes: the dfd's learned model (rt/semvs/dfd/model) when it has one;
  // else this lab-measured aperture; 0: none configured (a G-peak run without
  // a learned model is then refused).
  double aperture_radius_um = 0;
  // Teach: when no learned optics are on rt/semvs/dfd/model, ask dfd for a
  // training sweep (DFD_TRAIN_SWEEP, ± optics_sweep_half_um about the goal,
  // optics_sweep_frames frames) that learns them. auto: when dfd runs; on:
  // always (refused without dfd); off: never.
  std::string teach_learn_optics = "auto";
  double optics_sweep_half_um = 150;
  int optics_sweep_frames = 41;
  // Frames taken again, in all, when a frame's stage pose is stale or one of
  // its outputs (servo, dfd, tracker) does not come within output_wait_s; the
  // last attempt waits frame_timeout_s for them.
  int grab_retries = 5;
  double output_wait_s = 2;
  double frame_timeout_s = 20;
  double move_timeout_s = 60;
  std::string autofocus_method = "closed-loop";
  double calibration_timeout_s = 300;   // a calibration run, all views
  // Continuous mode: the velocity watchdog is this many loop periods; the
  // commanded velocity is scaled down (direction kept) to these rates.
  double velocity_timeout_periods = 3;
  // Aim each velocity at (frame pose + step) from where the stage is when it
  // is sent, not at the step from the frame (see RunPosition).
  bool latency_compensation = true;
  double max_speed_um_s = 1000;
  double max_rate_deg_s = 5;
  // Teach: sample G at ±0.15 and ±0.3 depth of field about the goal (two
  // frames each, the stage returns to the goal) and fit where G peaks; the
  // law's z then aims at that peak minus the offset, not at the peak.
  bool teach_g_peak = true;
  // Teach: measure the goal view's height map (dfd DFD_DEPTH_MAP, a focus
  // sweep through the stage that returns to the goal) before setting the
  // servo's desired image. auto: when dfd is running and the servo takes maps
  // from rt/semvs/dfd/depth_map; on: always (refused without dfd, an error if
  // the servo does not take it); off: never.
  std::string teach_depth_map = "auto";
  // Shown in the report beside the priors (e.g. that one is the simulator's truth).
  std::string priors_note;
  double pose_gain = 0.8;               // pose law: step = −gain × pose error (x, y, θz)
  HybridOptions hybrid;

  bool IsValid(std::string* why) const;
};

const OptionTable<Options>& OptionsTable();

// Throws InputError naming the option when a key is unknown or a value invalid.
inline Options ReadOptions(const YAML::Node& n) { return OptionsTable().Parse(n); }

}  // namespace semvs::supervisor
