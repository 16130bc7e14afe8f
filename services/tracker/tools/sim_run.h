#pragma once
// Simulated tracking runs (thesis §7.5): 4-DoF stage motion (x, y, z, rz with
// varying speeds and accelerations), frames rendered by semvs::sim, the
// depth models trained on a z sweep, the tracking session run over the
// sequence and its estimates compared with the simulator's truth. Shared by
// `semvs track` and `semvs bench track`.
#include <string>
#include <vector>

#include "semvs/common/frame.h"
#include "semvs/imaging/sim.h"
#include "semvs/tracker/session.h"

namespace semvs::tracker::simrun {

// Offset of the stage from the scenario's goal pose at time t.
struct MotionSample {
  double t_s = 0;
  double x_um = 0, y_um = 0, z_um = 0, rz_rad = 0;
};

// Presets: thesis-4dof (default, Fig. 7.13/7.14-like), fast (3x faster in
// x, y, rz), xy (no z), static, blur-swing (z through four depths of field and
// back, three times, while moving: issue 16, Fig. 7.5-7.7). One sample per
// frame, t = k * frame_time_s.
Result<std::vector<MotionSample>> MotionPreset(const std::string& name, int frames,
                                               double frame_time_s);
// CSV "t_s,x_um,y_um,z_um,rz_deg" per line ('#' comments, optional header).
Result<std::vector<MotionSample>> LoadMotionFile(const std::string& path);

struct SimFrame {
  Frame frame;          // frame.stage_pose = truth
};

struct Sequence {
  sim::Scenario scenario;
  sim::ColumnState column;
  std::vector<SimFrame> frames;
  std::vector<std::pair<double, Frame>> depth_sweep;  // (stage z, frame) at the goal x, y, rz
};

struct SequenceOptions {
  std::string scenario = "thesis-sem-1000x";
  double dwell_us = 0;             // 0: the scenario's scan speed
  double sweep_from_um = 0, sweep_to_um = -150, sweep_step_um = 10;  // relative to the goal z
  bool depth_sweep = true;
  uint64_t seed = 1;
};

Result<Sequence> RenderSequence(const std::vector<MotionSample>& motion, const SequenceOptions& options);

struct FrameRecord {
  int index = 0;
  double t_s = 0;
  Pose6 truth;
  Eigen::Vector2d truth_centre_px;   // where the template centre truly is
  FrameEstimate est;
  double centre_error_px = 0;
};

struct RunReport {
  std::vector<FrameRecord> frames;
  int frames_total = 0;
  int frames_tracked = 0;            // until the first loss (flagged, or > loss_error_px off)
  std::vector<int> lost_frames;      // flagged lost
  double rmse_x_um = 0, rmse_y_um = 0, rmse_rz_deg = 0;
  double rmse_z_sigma_um = 0, rmse_z_gradient_um = 0, rmse_z_pf_um = 0;
  int n_rmse = 0;
  double ms_per_frame = 0;           // tracking + pose + depth, mean
  double ms_per_frame_tracker = 0;   // the template tracker alone (timed separately)
  bool depth_trained = false;
  std::string depth_message;
};

struct RunOptions {
  SessionOptions session;            // intrinsics etc. are filled from the scenario
  int roi_size_px = 128;
  double loss_error_px = 3.0;
  bool train_depth = true;
};

// Tracks the sequence with a template cut at the centre of frame 0.
Result<RunReport> RunTracking(const Sequence& seq, const RunOptions& options);

// Session options for a scenario: nominal intrinsics (p = k M, centre u0, v0),
// the configured camera_T_stage and pivot, a particle filter on the sweep's range.
SessionOptions SessionOptionsFor(const Sequence& seq, Method method, WarpKind warp);

// Image position of the template centre at stage pose q (truth geometry).
Eigen::Vector2d TruthCentre(const Sequence& seq, const Eigen::Vector2d& centre_ref_px,
                            const Pose6& q_ref, const Pose6& q);

}  // namespace semvs::tracker::simrun
