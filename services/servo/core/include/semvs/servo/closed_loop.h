#pragma once
// The servo in a closed loop with the embedded simulator, in-process (no
// DDS): render at the stage pose, servo step, integrate the twist on the
// kinematic stage (kinematic_stage.h). Used by `semvs servo-sim`, `semvs bench
// servo` and the closed-loop tests. Target semvs_servo_sim (links the
// simulator; semvs_servo_core itself does not).
#include <cstdint>
#include <vector>

#include "semvs/imaging/sim.h"
#include "semvs/servo/photometric.h"

namespace semvs::servo {

struct ClosedLoopOptions {
  int dof = 5;                 // 5: parallel model, z held at focus; 6: all DoFs
  int max_iterations = 150;
  bool noise = true;           // noisy renders (seeded) or noise-free
  bool use_depth = true;       // give the servo the desired pose's depth map
  uint64_t seed = 0;           // 0: the scenario's seed
  // Converged: the commanded motion of the sample over one period stays below
  // this (px, translation of P_ref and rotation at the characteristic length)
  // for `patience` fine steps, after the staged weak DoFs were released.
  double stop_step_px = 0.05;
  int patience = 3;
  // Success (judged on the truth): |x|, |y| and |rz| * half width below this (px).
  double success_tolerance_px = 0.5;
  bool record = true;          // keep the per-iteration log

  bool IsValid(std::string* why) const;
};

struct LoopRecord {
  int iteration = 0;
  ServoPhase phase = ServoPhase::kFine;
  double error_mean_abs = 0;
  double error_rms = 0;
  Twist6 twist = Twist6::Zero();
  Pose6 pose_error;             // stage pose - goal, before the step
  double condition_number = 0;
  uint8_t weak_dof_mask = 0;
  double step_ms = 0;           // ServoStep only (render excluded)
};

struct ClosedLoopResult {
  bool converged = false;
  bool success = false;
  int iterations = 0;
  int coarse_steps = 0;
  // final_error = final − goal, beam-relative: with the image drift on, the
  // goal moved by the drift at the end (drift_end_um, camera x, y; truth).
  Pose6 start, final_pose, final_error;
  Eigen::Vector2d drift_end_um = Eigen::Vector2d::Zero();
  uint8_t dof_mask = 0;
  ServoDiagnostics final_diagnostics;
  double mean_step_ms = 0;
  std::vector<LoopRecord> log;
};

// The servo geometry of a scenario: projection and focal length from the
// column, cM_F = the nominal DefaultCameraTStage(W0) (not the scenario's
// truth: set a calibrated one from semvs hand-eye), P_ref = the pivot at the goal pose.
FeatureOptions FeatureOptionsFor(const sim::Microscope& microscope, const Pose6& goal);

// The column the loop renders with: the scenario's, focused on the goal.
sim::ColumnState LoopColumn(const sim::Microscope& microscope, const Pose6& goal);

// Desired image at `goal` (noisy with `seed` or noise-free; depth map when asked).
Result<DesiredImage> DesiredFromSim(const sim::Microscope& microscope, const Pose6& goal,
                                    const FeatureOptions& feature, bool noise, uint64_t seed, bool use_depth);

// Runs the loop from `start`; a status error when the servo refuses or fails.
Result<ClosedLoopResult> RunClosedLoop(const sim::Microscope& microscope, const Pose6& goal, const Pose6& start,
                                       const FeatureOptions& feature, const ServoOptions& servo,
                                       const ClosedLoopOptions& loop);

}  // namespace semvs::servo
