#include "sim_position.h"

#include "semvs/servo/kinematic_stage.h"
#include "sim_io.h"

namespace semvs::supervisor {

namespace {

PositionOptions LoopOptions(const SimPositionOptions& o, const Pose6& start_offset, sim::Projection projection) {
  PositionOptions po;
  po.mode = o.continuous ? Mode::kContinuous : Mode::kStep;
  po.law = o.pose_based ? Law::kPose : Law::kHybrid;
  po.coarse = o.coarse;
  po.start_offset = start_offset;
  po.hybrid = o.hybrid;
  if (projection == sim::Projection::kPerspective && o.perspective_laws) {
    if (po.hybrid.tilt_mean_window == 0) po.hybrid.tilt_mean_window = 6;
    po.hybrid.z_by_intensity_final = true;
  }
  po.pose_gain = o.pose_gain;
  po.snapshot_every = o.snapshot_every;
  // The stage core's speed limits (a little under: the stage refuses more).
  const stage::Limits limits;
  for (int k = 0; k < 6; ++k) po.max_rates[k] = 0.95 * limits.MaxSpeed(k);
  return po;
}

}  // namespace

std::vector<std::string> UsesTruth(const SimPositionOptions& o) {
  std::vector<std::string> t;
  if (o.use_depth) t.push_back("height_map");
  t.push_back("in_focus_wd");
  return t;
}

// The optics from the loop's own stage sweep about the goal: ±150 µm first,
// widened (×2, up to 1.2 mm) until the sweep spans ±2.5 learned depths of
// field (a 60x optical column's is several times the SEM's).
static Result<dfd::LearnedOptics> LearnSimOptics(SimIo& io) {
  Status last = Failed("no sweep");
  for (double half_um = 150; half_um <= 1200; half_um *= 2) {
    auto o = io.LearnOptics(half_um, 41);
    if (o.ok() && 2.5 * o->depth_of_field_um <= half_um) return o;
    last = o.ok() ? Failed("sweep of +-" + std::to_string(half_um) + " um spans less than 2.5 depths of field")
                  : o.status();
  }
  return Status(last.code(), "optics not learned: " + last.message());
}

// Teach at the goal (ideal autofocus there), G peak about it, the focus
// change if any, then the shipped loop from the start offset.

Result<SimPositionResult> RunSimPosition(const SimPositionOptions& o) {
  std::string why;
  if (!o.hybrid.IsValid(&why)) return InvalidInput(why);
  if (o.teach_frame_averaging < 0 || o.teach_frame_averaging > 256)
    return InvalidInput("teach_frame_averaging must be in [0, 256] (0: automatic)");
#ifndef SEMVS_HAVE_TRACKER
  if (o.pose_based) return InvalidInput("pose-based mode needs the tracker (built without it)");
#endif
  const sim::Scenario scn = sim::LoadScenario(o.scenario);
  const sim::Microscope mic(scn);
  sim::ColumnState column = scn.column;
  column.working_distance_mm = mic.InFocusWorkingDistanceMm(scn.goal_pose);  // ideal autofocus (see header)
  SimIoOptions so;
  so.noise = o.noise;
  so.normalize = o.normalize;
  so.use_depth = o.use_depth;
  const bool perspective_laws = o.perspective_laws && scn.column.projection == sim::Projection::kPerspective;
  so.dof_mask = o.dof_mask ? o.dof_mask : (perspective_laws ? servo::kDof6 : 0);
  so.teach_frame_averaging = o.teach_frame_averaging > 0 ? o.teach_frame_averaging : (perspective_laws ? 8 : 1);
  so.motion_bands = o.motion_bands;
  so.seed = o.seed;
  SimIo io(scn, column, scn.goal_pose, so);
  auto taught = io.TeachHere(0);
  if (!taught.ok()) return taught.status();
  Teach taught_value = std::move(taught).value();
  Teach* teach = &taught_value;
  int g_peak_sweeps = 0;
  double g_peak_brightness_change = 0;
  auto optics = LearnSimOptics(io);
  if (!optics.ok()) return optics.status();
  teach->depth_of_field_um = optics->DepthOfFieldUmAt(column.working_distance_mm, optics->pixel_size_um);
  if (o.teach_g_peak) {
    auto peak = MeasureGPeak(io, teach->depth_of_field_um);
    if (!peak.ok()) return peak.status();
    if (!peak->measured) return Failed("G peak not measured: " + peak->why);
    teach->g_peak_offset_um = peak->offset_um;
    g_peak_sweeps = peak->sweeps;
    g_peak_brightness_change = peak->brightness_change;
  }
  // A focus change after the teach (see the options), restored or not.
  if (!o.restore_taught_wd) io.column().working_distance_mm += o.wd_change_mm;
  const Pose6 offset = o.override_start ? o.start_offset : scn.start_offset;
  auto run = RunPosition(io, LoopOptions(o, offset, scn.column.projection), *teach);
  if (!run.ok()) return run.status();
  SimPositionResult res;
  res.g_peak_offset_um = teach->g_peak_offset_um;
  res.g_peak_sweeps = g_peak_sweeps;
  res.g_peak_brightness_change = g_peak_brightness_change;
  res.optics_source = "learned: the loop's own stage sweep at teach (LearnOpticsFromSweep)";
  res.depth_of_field_um = teach->depth_of_field_um;
  res.depth_of_field_std_um = optics->depth_of_field_std_um;
  res.aperture_radius_um = optics->aperture_radius_um;
  res.aperture_radius_std_um = optics->aperture_radius_std_um;
  res.start_error = servo::PoseDifference(Pose6::FromVector(scn.goal_pose.AsVector() + offset.AsVector()), scn.goal_pose);
  res.converged = run->converged;
  res.final_stage = ToString(run->outcome);
  res.iterations = run->iterations;
  res.stages = run->stages;
  res.history = std::move(run->history);
  res.initial = run->initial;
  res.desired = teach->desired;
  res.error_images = std::move(run->error_images);
  res.compute_ms_mean = run->compute_ms_mean;
  res.period_s = run->period_s;
  res.sim_time_s = io.sim_time_s();
  res.final_error_stage = servo::PoseDifference(io.TruePose(), scn.goal_pose);
  // The image drift moves the pose at which the view equals the taught one:
  // a drift d (camera x, y) is undone by the stage at goal + (−d_x, +d_y)
  // (X_c = x_F, Y_c = −y_F); the beam-relative error is measured from there.
  res.drift_end_um = mic.DriftUm(res.sim_time_s) - mic.DriftUm(0);
  res.final_error = res.final_error_stage;
  res.final_error.x_um += res.drift_end_um.x();
  res.final_error.y_um -= res.drift_end_um.y();
  return res;
}

}  // namespace semvs::supervisor
