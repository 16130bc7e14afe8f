#include "sim_position.h"

#include <algorithm>
#include <chrono>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "semvs/dfd/gradient.h"
#include "semvs/imaging/sim.h"
#include "semvs/servo/kinematic_stage.h"
#include "semvs/servo/photometric.h"
#include "semvs/stage/motion.h"
#ifdef SEMVS_HAVE_TRACKER
#include "semvs/tracker/session.h"
#endif

namespace semvs::supervisor {

namespace {
using Ms = std::chrono::duration<double, std::milli>;
auto Now() { return std::chrono::steady_clock::now(); }

Pose6 Compose(const Pose6& goal, const Pose6& offset) {
  return Pose6::FromVector(goal.AsVector() + offset.AsVector());
}
}  // namespace

Result<SimPositionResult> RunSimPosition(const SimPositionOptions& o) {
  std::string why;
  if (!o.hybrid.IsValid(&why)) return InvalidInput(why);
  sim::Scenario scn = sim::LoadScenario(o.scenario);
  const sim::Microscope mic(scn);
  sim::ColumnState column = scn.column;
  // Ideal autofocus at the goal (see header).
  column.working_distance_mm = mic.InFocusWorkingDistanceMm(scn.goal_pose);
  HybridOptions hybrid = o.hybrid;
  hybrid.depth_of_field_um = mic.DepthOfFieldUm(column);

  double sim_time_s = 0;                      // simulated lab time: scans, compute, moves
  auto render = [&](const Pose6& q, uint64_t seed) {
    return o.noise ? mic.Render(q, column, seed, sim_time_s) : mic.RenderNoiseFree(q, column);
  };
  const sim::SimImage desired = render(scn.goal_pose, o.seed * 7919);
  servo::FeatureOptions fo;
  fo.projection = column.projection == sim::Projection::kParallel ? servo::ProjectionModel::kParallel
                                                                   : servo::ProjectionModel::kPerspective;
  fo.camera_T_stage = servo::DefaultCameraTStage(scn.physics.nominal_wd_mm);
  auto des = servo::DesiredImage::Make(desired.frame, fo, o.use_depth ? desired.depth_um : cv::Mat());
  if (!des.ok()) return des.status();
  servo::ServoOptions so;
  so.dof_mask = o.dof_mask ? static_cast<uint8_t>(o.dof_mask) : servo::kDof5;
  so.coarse.enabled = o.coarse;
  so.normalize_intensity = o.normalize;
  dfd::GradientOptions go;
  // Climbing G needs its direction, not a depth estimate: far out of focus
  // (2 mm at 60x) G is within 2x of what the noise alone gives, still
  // monotonic in z. Refuse only what is indistinguishable from noise.
  go.min_texture_ratio = 1.2;
  dfd::GradientWorkspace gws;
  auto gd = dfd::ComputeGradientFeature(desired.frame.image, {}, go, &gws);
  if (!gd.ok()) return gd.status();
  // Normalised G: per unit grey-level variance of the frame (a detector gain
  // g scales G by g^2 and the variance by g^2; an offset changes neither).
  auto g_of = [&](const cv::Mat& img, double g_raw) {
    if (!o.normalize) return g_raw;
    cv::Scalar m, sd;
    cv::meanStdDev(img, m, sd);
    return sd[0] > 0 ? g_raw / (sd[0] * sd[0]) : 0.0;
  };
  const double g_desired = g_of(desired.frame.image, gd->g_per_pixel);
  // Teach: G about the goal (±0.15, ±0.3 DoF, two frames each) → where G peaks.
  if (o.teach_g_peak) {
    std::deque<ZSample> about;
    const double h = 0.15 * hybrid.depth_of_field_um;
    uint64_t k = 0;
    for (int i = -2; i <= 2; ++i) {
      ZSample smp{i * h, 0, 0};
      for (int rep = 0; rep < 2; ++rep) {
        Pose6 q = scn.goal_pose;
        q.z_um += i * h;
        const cv::Mat img = render(q, o.seed * 31337 + ++k).frame.image;
        auto gi = dfd::ComputeGradientFeature(img, {}, go, &gws);
        if (!gi.ok()) return gi.status();
        smp.g += g_of(img, gi->g_per_pixel);
        ++smp.count;
      }
      smp.g /= smp.count;
      about.push_back(smp);
    }
    auto off = TeachGPeak(about);
    if (!off.ok()) return off.status();
    hybrid.g_peak_offset_um = *off;
  }

#ifdef SEMVS_HAVE_TRACKER
  // Pose-based mode: a tracking session on the desired image (template: the
  // central half of the frame), pose in stage coordinates relative to the
  // taught goal (the stage's encoders at teach).
  std::optional<tracker::TrackingSession> session;
  tracker::SessionOptions tso;
  if (o.pose_based) {
    const double ppu = mic.PixelsPerUm(column);
    tso.tracker.method = tracker::Method::kZncc;
    tso.intrinsics = {tracker::ProjectionModel::kParallel, ppu, ppu, (column.width - 1) * 0.5,
                      (column.height - 1) * 0.5};
    tso.reference_depth_um = scn.physics.nominal_wd_mm * 1000;
    tso.camera_T_stage = tracker::SessionOptions::DefaultCameraTStage(scn.physics.nominal_wd_mm * 1000);
    tso.pivot_um = scn.pivot_um;
    tso.depth_source = tracker::DepthSource::kNone;
    if (std::string w; !tso.IsValid(&w)) return InvalidInput("tracker options: " + w);
  }
#else
  if (o.pose_based) return InvalidInput("pose-based mode needs the tracker (built without it)");
#endif
  SimPositionResult res;
  res.g_peak_offset_um = hybrid.g_peak_offset_um;
  Pose6 pose = Compose(scn.goal_pose, o.override_start ? o.start_offset : scn.start_offset);
  res.start_error = servo::PoseDifference(pose, scn.goal_pose);
  const Pose6 start_pose = pose;
  const stage::Limits limits;                 // the stage's defaults (speeds, accelerations)
  const double settle_s = stage::StageOptions{}.settle_time_s;
  const double frame_s = column.FrameTimeS();
  // A focus change after the teach (see the options), restored or not.
  if (!o.restore_taught_wd) column.working_distance_mm += o.wd_change_mm;
  Twist6 velocity = Twist6::Zero();           // continuous mode: the stage's current velocity
  HybridState hs;
  servo::ServoState ss;
  servo::ServoWorkspace sws;
  double compute_sum = 0;
  for (int it = 0; it < hybrid.max_iterations; ++it) {
    IterationRecord rec;
    rec.iteration = it;
    auto t0 = Now();
    const Pose6 p0 = pose;  // the stage at scan start: the frame's stamp
    const uint64_t seed_it = o.seed * 104729 + static_cast<uint64_t>(it);
    const sim::SimImage cur =
        o.continuous ? mic.RenderDuringMotion(
                           [&](double dt) { return servo::ApplyTwist(p0, velocity, dt, scn.pivot_um,
                                                                     fo.reference_point_stage_um); },
                           column, seed_it, sim_time_s, o.motion_bands)
                     : render(pose, seed_it);
    auto t1 = Now();
    servo::ServoOptions step_opts = so;
    // The coarse alignment is for the in-plane stages only.
    step_opts.coarse.enabled = so.coarse.enabled && hs.stage != Stage::kDepth;
    const servo::ServoOutput sv = servo::ServoStep(cur.frame, *des, step_opts, ss, &sws);
    auto t2 = Now();
    auto g = dfd::ComputeGradientFeature(cur.frame.image, {}, go, &gws);
    auto t3 = Now();
    Observation obs;
    obs.g = g.ok() ? g_of(cur.frame.image, g->g_per_pixel) : 0;
    obs.g_desired = g_desired;
    obs.error_mean_abs = sv.diagnostics.error_mean_abs;
    obs.intensity_valid = sv.status.ok();
    obs.intensity_twist = sv.twist;
#ifdef SEMVS_HAVE_TRACKER
    // A coarse-alignment step (servo phase correlation) is taken as is; the
    // track starts after it, inside the tracker's basin.
    if (o.pose_based && !(sv.phase == servo::ServoPhase::kCoarse && sv.status.ok())) {
      obs.intensity_valid = false;
      obs.intensity_twist.setZero();
      if (hs.stage != Stage::kDepth) {
        // The track starts once z is coarse-focused (a 120 um blur hides the template).
        if (!session) {
          auto created = tracker::TrackingSession::Create(desired.frame, cv::Rect(column.width / 4, column.height / 4,
                                                                                  column.width / 2, column.height / 2),
                                                          tso);
          if (!created.ok()) return created.status();
          session.emplace(std::move(created).value());
        }
        const tracker::FrameEstimate est = session->Step(cur.frame);
        if (est.pose_valid && est.track.state.status == tracker::TrackStatus::kOk) {
          obs.intensity_twist = PoseLawStep(est.stage_pose, scn.goal_pose, o.pose_gain);
          obs.intensity_valid = true;
        }
      }
    }
#endif
    obs.dofs_pending = so.staged_weak_dofs && !sv.next_state.weak_released && sv.diagnostics.held_dof_mask != 0;
    obs.period_s = so.period_s;
    // The stage state at scan start plus its velocity: the frame as a whole
    // shows the stage where it was at mid-scan.
    const Pose6 mid = servo::ApplyTwist(p0, velocity, 0.5 * frame_s, scn.pivot_um, fo.reference_point_stage_um);
    if (o.continuous) obs.z_measured_um = mid.z_um - start_pose.z_um;
    const HybridCommand cmd = HybridStep(obs, hs, hybrid);
    auto t4 = Now();
    if (hs.stage != Stage::kDepth) ss = sv.next_state;
    rec.stage = ToString(hs.stage);
    rec.error = servo::PoseDifference(pose, scn.goal_pose);
    rec.step = cmd.step;
    rec.error_mean_abs = obs.error_mean_abs;
    rec.g = obs.g;
    rec.g_desired = g_desired;
    rec.condition_number = sv.diagnostics.condition_number;
    rec.acquire_ms = Ms(t1 - t0).count();
    rec.servo_ms = Ms(t2 - t1).count();
    rec.dfd_ms = Ms(t3 - t2).count();
    rec.supervisor_ms = Ms(t4 - t3).count();
    compute_sum += rec.servo_ms + rec.dfd_ms + rec.supervisor_ms;
    if (it == 0) {
      res.initial = cur.frame.image.clone();
      res.desired = desired.frame.image.clone();
    }
    const bool snap = o.snapshot_every > 0 ? (it % o.snapshot_every == 0)
                                           : (o.snapshot_every < 0 && (it & (it - 1)) == 0);
    if (o.snapshot_every != 0 && (it == 0 || snap || cmd.done)) {
      cv::Mat diff;
      cv::absdiff(cur.frame.image, desired.frame.image, diff);
      res.error_images.emplace_back(it, diff);
    }
    res.history.push_back(rec);
    hs = cmd.next;
    const double compute_s = 1e-3 * (rec.servo_ms + rec.dfd_ms + rec.supervisor_ms);
    if (!o.continuous) {
      // Step mode: move (synchronised trapezoid), settle, then scan again.
      const Pose6 next = servo::ApplyTwist(pose, cmd.step, 1.0, scn.pivot_um, fo.reference_point_stage_um);
      const double move_s =
          cmd.step.norm() > 0 ? stage::PlanLine(stage::ToCoords(pose), stage::ToCoords(next), limits).duration_s : 0;
      sim_time_s += frame_s + compute_s + move_s + (move_s > 0 ? settle_s : 0);
      pose = next;
    } else {
      // Continuous: the stage kept its velocity during the scan and the
      // compute; the new velocity aims at p0 + step from where it is now,
      // to be reached over the next period (the displacement already in
      // flight is not commanded twice).
      const double period_s = frame_s + compute_s;
      const Pose6 p1 = servo::ApplyTwist(p0, velocity, period_s, scn.pivot_um, fo.reference_point_stage_um);
      sim_time_s += period_s;
      Twist6 remaining = cmd.step - velocity * (period_s - 0.5 * frame_s);  // from mid-scan to now
      velocity = cmd.done ? Twist6::Zero() : Twist6(remaining / period_s);
      for (int k = 0; k < 6; ++k)
        velocity[k] = std::clamp(velocity[k], -limits.MaxSpeed(k), limits.MaxSpeed(k));
      pose = p1;
    }
    if (cmd.done) break;
  }
  res.iterations = static_cast<int>(res.history.size());
  res.converged = hs.stage == Stage::kConverged;
  res.final_stage = ToString(hs.stage);
  res.final_error_stage = servo::PoseDifference(pose, scn.goal_pose);
  // The image drift moves the pose at which the view equals the taught one:
  // a drift d (camera x, y) is undone by the stage at goal + (−d_x, +d_y)
  // (X_c = x_F, Y_c = −y_F); the beam-relative error is measured from there.
  res.drift_end_um = mic.DriftUm(sim_time_s) - mic.DriftUm(0);
  res.final_error = res.final_error_stage;
  res.final_error.x_um += res.drift_end_um.x();
  res.final_error.y_um -= res.drift_end_um.y();
  res.compute_ms_mean = res.iterations ? compute_sum / res.iterations : 0;
  res.sim_time_s = sim_time_s;
  return res;
}

}  // namespace semvs::supervisor
