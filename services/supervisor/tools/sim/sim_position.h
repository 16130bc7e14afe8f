#pragma once
// The shipped positioning loop (RunPosition, position_loop.h) in one process
// against the simulator: what `semvs bench position` and `semvs position-sim`
// measure (compute per iteration, accuracy, success rate) without DDS in the
// way. The port is SimIo (sim_io.h): the renderer, the servo / dfd / tracker
// cores and the stage core's motion model. Like the service: teach at the
// goal, G peak about it, move to the start offset, then the loop.
//
// What it assumes, stated: autofocus is ideal here (the column is set to the
// simulator's in-focus WD at the goal; the demo runs the real autofocus
// service instead); the servo gets the nominal cM_F (an estimate), not the
// simulator's truth; the simulator is never asked for the pose error except
// to report it.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/pose.h"
#include "semvs/common/status.h"
#include "report/report.h"
#include "semvs/supervisor/hybrid.h"
#include "semvs/supervisor/position_loop.h"

namespace semvs::supervisor {

struct SimPositionOptions {
  std::string scenario = "thesis-sem-1000x";
  bool override_start = false;
  Pose6 start_offset;           // used when override_start
  bool coarse = false;          // phase-correlation coarse alignment first
  uint64_t seed = 1;
  bool noise = true;
  bool use_depth = false;       // give the servo the per-pixel depth map
  bool teach_g_peak = true;
  // Continuous mode: velocity streaming; each frame is scanned while the
  // stage moves (rendered in `motion_bands` bands at their own scan time)
  // and stamped with the stage readback at scan start. Step mode (default):
  // move, settle, scan.
  bool continuous = false;
  int motion_bands = 8;
  // Pose-based mode (second mode of issue #10): x, y, θz from the tracker's
  // pose estimate (ZNCC template tracking + registration, thesis ch. 7)
  // instead of the photometric twist; z by gradient as in the hybrid law;
  // tilt is not observed by the tracker (parallel model) and held.
  bool pose_based = false;
  double pose_gain = 0.8;     // measure where G peaks about the goal at teach
  // Robustness (issue 16). The simulator's time effects (drift, brightness
  // wander/steps) follow the simulated lab clock: the teach is at t = 0,
  // every frame at the run's sim_time_s.
  // Normalised laws: the servo maps the current image onto the desired
  // one's mean/std (ServoOptions::normalize_intensity) and G is divided by
  // the frame's grey-level variance (gain- and offset-free), at teach too.
  bool normalize = false;
  // A focus change after the teach (mm of WD, e.g. an operator refocus):
  // with the WD rotation/scale effect on, the image turns and scales.
  // restore_taught_wd sets the column back to the taught WD before the run
  // (the supervisor knows it exactly); false leaves the change in place.
  double wd_change_mm = 0;
  bool restore_taught_wd = true;
  int dof_mask = 0;           // servo DoFs; 0: 5 DoF (vx, vy, wx, wy, wz), 6 under perspective_laws
  // Under a perspective column (the optical 60x scenarios; the lab knows its
  // instrument's model), issue 16: the servo controls all 6 DoFs, the tilt
  // must settle on the plateau (HybridOptions::tilt_mean_window, 6 unless
  // set) and z comes from the intensity law after the G refinement
  // (z_by_intensity_final). Parallel columns (SEM) are unchanged.
  bool perspective_laws = true;
  // Frame averaging of the teach scan (SimIoOptions::teach_frame_averaging);
  // 0: 8 under perspective_laws and a perspective column, else 1.
  int teach_frame_averaging = 0;
  HybridOptions hybrid;
  int snapshot_every = 0;       // keep error images every N iterations (0: none; -1: 0, 1, 2, 4, 8, ... and the last)
};

struct SimPositionResult {
  bool converged = false;
  std::string final_stage;
  int iterations = 0;
  Pose6 start_error;
  Pose6 final_error;            // beam-relative: stage pose − the goal moved by the image drift (= stage − goal without drift)
  Pose6 final_error_stage;      // stage pose − goal in the stage frame (differs from final_error by the drift)
  Eigen::Vector2d drift_end_um = Eigen::Vector2d::Zero();  // image drift at the end (camera frame, truth)
  std::vector<IterationRecord> history;
  cv::Mat initial, desired;
  std::vector<std::pair<int, cv::Mat>> error_images;  // (iteration, |I − I*| as 8-bit)
  double g_peak_offset_um = 0;  // measured at teach
  int g_peak_sweeps = 0;        // G sweeps taken at teach (> 1: a brightness change was seen)
  double g_peak_brightness_change = 0;  // of the sweep used (GPeak::brightness_change)
  // The optics the G-peak and z steps used: learned from the loop's own
  // stage sweep at teach (SimIo::LearnOptics), never the scenario's.
  std::string optics_source;
  double depth_of_field_um = 0, depth_of_field_std_um = 0;
  double aperture_radius_um = 0, aperture_radius_std_um = 0;
  double sim_time_s = 0;        // simulated lab time: scans + compute (+ moves and settling in step mode)
  double compute_ms_mean = 0;   // servo + dfd + supervisor per iteration
  double period_s = 0;          // continuous: the loop period the loop measured
  std::vector<StageVisit> stages;  // the law's stage sequence (ends with the outcome)
  static constexpr const char* kActuator = "stage core";  // what moved: semvs_stage_core's motion model
};

Result<SimPositionResult> RunSimPosition(const SimPositionOptions& options);

// The simulator truths a run with `options` hands the loop (issue 15): the
// per-pixel depth ("height_map", use_depth) and the in-focus working distance
// ("in_focus_wd": ideal autofocus). The optics are learned (no truth). For
// the benches' "uses_truth".
std::vector<std::string> UsesTruth(const SimPositionOptions& options);

}  // namespace semvs::supervisor
