#include "semvs/servo/closed_loop.h"

#include <chrono>
#include <cmath>

#include "semvs/servo/kinematic_stage.h"

namespace semvs::servo {

bool ClosedLoopOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (dof != 5 && dof != 6) return fail("dof must be 5 or 6");
  if (max_iterations < 1 || max_iterations > 100000) return fail("max_iterations must be in [1, 100000]");
  if (!(stop_step_px > 0)) return fail("stop_step_px must be > 0");
  if (patience < 1) return fail("patience must be >= 1");
  if (!(success_tolerance_px > 0)) return fail("success_tolerance_px must be > 0");
  return true;
}

sim::ColumnState LoopColumn(const sim::Microscope& microscope, const Pose6& goal) {
  sim::ColumnState column = microscope.scenario().column;
  column.working_distance_mm = microscope.InFocusWorkingDistanceMm(goal);
  return column;
}

FeatureOptions FeatureOptionsFor(const sim::Microscope& microscope, const Pose6& goal) {
  const sim::Scenario& sc = microscope.scenario();
  FeatureOptions f;
  // The nominal cM_F, as a lab has it before a hand-eye calibration: the
  // scenario's truth (camera_T_stage_error) is never handed to the servo.
  f.camera_T_stage = DefaultCameraTStage(sc.physics.nominal_wd_mm);
  f.reference_point_stage_um = StageTPlate(goal, sc.pivot_um) * sc.pivot_um;
  if (sc.column.projection == sim::Projection::kPerspective) {
    f.projection = ProjectionModel::kPerspective;
    // sim.h: f_px = p * W0 (p at the nominal distance).
    f.focal_px = microscope.PixelsPerUm(sc.column) * sc.physics.nominal_wd_mm * 1000.0;
  }
  return f;
}

Result<DesiredImage> DesiredFromSim(const sim::Microscope& microscope, const Pose6& goal,
                                    const FeatureOptions& feature, bool noise, uint64_t seed, bool use_depth) {
  const sim::ColumnState column = LoopColumn(microscope, goal);
  const sim::SimImage img = noise ? microscope.Render(goal, column, seed) : microscope.RenderNoiseFree(goal, column);
  return DesiredImage::Make(img.frame, feature, use_depth ? img.depth_um : cv::Mat());
}

Result<ClosedLoopResult> RunClosedLoop(const sim::Microscope& microscope, const Pose6& goal, const Pose6& start,
                                       const FeatureOptions& feature, const ServoOptions& servo_in,
                                       const ClosedLoopOptions& loop) {
  std::string why;
  if (!loop.IsValid(&why)) return InvalidInput("closed loop: " + why);
  ServoOptions servo = servo_in;
  if (servo.dof_mask == 0) servo.dof_mask = loop.dof == 5 ? kDof5 : kDof6;
  if (!servo.IsValid(&why)) return InvalidInput("servo options: " + why);
  const sim::Scenario& sc = microscope.scenario();
  const uint64_t seed = loop.seed ? loop.seed : sc.seed;
  auto desired = DesiredFromSim(microscope, goal, feature, loop.noise, seed, loop.use_depth);
  if (!desired.ok()) return desired.status();
  const sim::ColumnState column = LoopColumn(microscope, goal);
  // The twist is expressed at P_ref = the pivot (FeatureOptionsFor); in the
  // plate frame that is the pivot itself.
  const Eigen::Vector3d ref_o = sc.pivot_um;

  ClosedLoopResult r;
  r.start = start;
  if (loop.dof == 5) r.start.z_um = goal.z_um;  // z held at focus
  Pose6 q = r.start;
  ServoState state;
  ServoWorkspace ws;
  const double p = desired->pixels_per_um(), L = desired->characteristic_length_um();
  int quiet = 0;
  double step_ms_sum = 0;
  // The simulator's time effects (drift, brightness) follow a lab clock:
  // the desired image at t = 0, one scan plus one servo period per iteration.
  const double iteration_s = column.FrameTimeS() + servo.period_s;
  double t_s = 0;
  for (int it = 0; it < loop.max_iterations; ++it) {
    t_s = (it + 1) * iteration_s;
    const sim::SimImage img = loop.noise ? microscope.Render(q, column, seed + 1000 + uint64_t(it), t_s)
                                         : microscope.RenderNoiseFree(q, column);
    const auto t0 = std::chrono::steady_clock::now();
    const ServoOutput out = ServoStep(img.frame, *desired, servo, state, &ws);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    step_ms_sum += ms;
    if (!out.status.ok()) return out.status;
    r.iterations = it + 1;
    r.dof_mask = out.dof_mask;
    r.final_diagnostics = out.diagnostics;
    if (loop.record) {
      LoopRecord rec;
      rec.iteration = it;
      rec.phase = out.phase;
      rec.error_mean_abs = out.diagnostics.error_mean_abs;
      rec.error_rms = out.diagnostics.error_rms;
      rec.twist = out.twist;
      rec.pose_error = PoseDifference(q, goal);
      rec.condition_number = out.diagnostics.condition_number;
      rec.weak_dof_mask = out.diagnostics.weak_dof_mask;
      rec.step_ms = ms;
      r.log.push_back(rec);
    }
    if (out.phase == ServoPhase::kCoarse) ++r.coarse_steps;
    q = ApplyTwist(q, out.twist, servo.period_s, sc.pivot_um, ref_o);
    state = out.next_state;
    // Held DoFs do not move; the others must all have come to rest, after
    // the staged schedule has released the weak ones.
    const Twist6 moving = out.twist;
    const double move_px = std::max(moving.head<3>().norm(), moving.tail<3>().norm() * L) * servo.period_s * p;
    const bool staged_done = !servo.staged_weak_dofs || state.weak_released;
    quiet = (out.phase == ServoPhase::kFine && staged_done && move_px < loop.stop_step_px) ? quiet + 1 : 0;
    if (quiet >= loop.patience) {
      r.converged = true;
      break;
    }
  }
  r.final_pose = q;
  r.final_error = PoseDifference(q, goal);
  // Beam-relative: a drift d (camera x, y) moves the pose where the view is
  // the taught one to goal + (−d_x, +d_y) (X_c = x_F, Y_c = −y_F).
  if (loop.noise) r.drift_end_um = microscope.DriftUm(t_s) - microscope.DriftUm(0);
  r.final_error.x_um += r.drift_end_um.x();
  r.final_error.y_um -= r.drift_end_um.y();
  r.mean_step_ms = step_ms_sum / std::max(1, r.iterations);
  const double tol_um = loop.success_tolerance_px / p;
  const double half_width_px = 0.5 * desired->width();
  r.success = std::fabs(r.final_error.x_um) < tol_um && std::fabs(r.final_error.y_um) < tol_um &&
              std::fabs(r.final_error.rz_rad) * half_width_px < loop.success_tolerance_px;
  return r;
}

}  // namespace semvs::servo
