#include "sim_io.h"

#include <opencv2/imgproc.hpp>

#include "semvs/servo/kinematic_stage.h"
#ifdef SEMVS_HAVE_TRACKER
#include "semvs/tracker/session.h"
#endif

namespace semvs::tracker {
#ifndef SEMVS_HAVE_TRACKER
class TrackingSession {};
#endif
}  // namespace semvs::tracker

namespace semvs::supervisor {
namespace {
using Ms = std::chrono::duration<double, std::milli>;
auto Now() { return std::chrono::steady_clock::now(); }
}  // namespace

SimIo::SimIo(const sim::Scenario& scenario, const sim::ColumnState& column, const Pose6& start_pose,
             const SimIoOptions& options)
    : scenario_(scenario), mic_(scenario_), column_(column), o_(options), rng_(options.seed * 6151 + 7) {
  stage_options_.pivot_um = scenario.pivot_um;
  stage_options_.initial_pose = start_pose;
  stage_options_.seed = options.seed;
  stage_ = stage::InitialState(stage_options_, 0);
  features_.projection = column.projection == sim::Projection::kParallel ? servo::ProjectionModel::kParallel
                                                                         : servo::ProjectionModel::kPerspective;
  features_.camera_T_stage = servo::DefaultCameraTStage(scenario.physics.nominal_wd_mm);
  servo_options_.dof_mask = o_.dof_mask ? static_cast<uint8_t>(o_.dof_mask) : servo::kDof5;
  servo_options_.normalize_intensity = o_.normalize;
  servo_options_.coarse.enabled = false;
  // Climbing G needs its direction, not a depth estimate: far out of focus
  // (2 mm at 60x) G is within 2x of what the noise alone gives, still
  // monotonic in z. Refuse only what is indistinguishable from noise.
  gradient_.min_texture_ratio = 1.2;
  MarkWall();
}

SimIo::~SimIo() = default;

void SimIo::AdvanceTime(double dt_s) {
  if (!(dt_s > 0)) return;
  stage_ = stage::Advance(stage_, dt_s, stage_options_).state;
  sim_time_s_ += dt_s;
}

void SimIo::ChargeCompute() { AdvanceTime(std::chrono::duration<double>(Now() - wall_mark_).count()); }

Pose6 SimIo::Readback() const { return stage::StatusOf(stage_, stage_options_).pose; }

double SimIo::NowS() {
  ChargeCompute();
  MarkWall();
  return sim_time_s_;
}

// One scan from now: at rest a plain render; moving, bands at their own time
// along the stage's motion model. The stamp is the readback at scan start.
sim::SimImage SimIo::Scan() {
  const uint64_t seed = o_.seed * 104729 + ++frames_;
  const bool moving = stage_.Phase() == stage::MotionPhase::kMoving;
  const Pose6 readback = Readback();
  sim::SimImage img;
  if (moving && o_.noise) {
    const stage::MotionState at_start = stage_;
    img = mic_.RenderDuringMotion(
        [&](double dt) { return stage::ToPose(stage::Advance(at_start, dt, stage_options_).state.q); }, column_, seed,
        sim_time_s_, o_.motion_bands);
  } else {
    img = o_.noise ? mic_.Render(TruePose(), column_, seed, sim_time_s_) : mic_.RenderNoiseFree(TruePose(), column_);
  }
  img.frame.stage_pose = readback;
  AdvanceTime(column_.FrameTimeS());
  return img;
}

// G per pixel; normalised: per unit grey-level variance of the frame (a
// detector gain g scales G by g^2 and the variance by g^2; an offset changes neither).
double SimIo::GOf(const cv::Mat& image, bool* ok, std::string* why) {
  auto g = dfd::ComputeGradientFeature(image, {}, gradient_, &gradient_ws_);
  *ok = g.ok();
  if (!g.ok()) {
    *why = g.status().ToString();
    return 0;
  }
  if (!o_.normalize) return g->g_per_pixel;
  cv::Scalar m, sd;
  cv::meanStdDev(image, m, sd);
  return sd[0] > 0 ? g->g_per_pixel / (sd[0] * sd[0]) : 0.0;
}

void SimIo::ServoOn(const sim::SimImage& cur, Acquired* a) {
  const servo::ServoOutput sv = servo::ServoStep(cur.frame, *desired_, servo_options_, servo_state_, &servo_ws_);
  ServoReading& r = a->servo;
  r.ok = sv.status.ok();
  if (r.ok) servo_state_ = sv.next_state;
  r.twist = sv.twist;
  r.period_s = servo_options_.period_s;
  r.phase = sv.phase == servo::ServoPhase::kCoarse ? ServoPhase::kCoarse : ServoPhase::kFine;
  r.held_dof_mask = sv.diagnostics.held_dof_mask;
  r.dofs_pending = servo_options_.staged_weak_dofs && !sv.next_state.weak_released && r.held_dof_mask != 0;
  r.error_mean_abs = sv.diagnostics.error_mean_abs;
  r.condition_number = sv.diagnostics.condition_number;
}

Result<Acquired> SimIo::Acquire(const AcquireRequest& req) {
  ChargeCompute();
  Acquired a;
  const auto t0 = Now();
  const sim::SimImage cur = Scan();
  const auto t1 = Now();
  a.frame_stamp_s = sim_time_s_;  // the scan has ended: the frame is "published" now
  a.frame_seq = frames_;
  a.image = cur.frame.image;
  a.stage_pose = cur.frame.stage_pose;
  a.scan_s = column_.FrameTimeS();
  if (req.with_servo) {
    if (!desired_) return Failed("no desired image: teach first");
    ServoOn(cur, &a);
  }
  const auto t2 = Now();
  a.g = GOf(cur.frame.image, &a.g_ok, &a.g_message);
  const auto t3 = Now();
#ifdef SEMVS_HAVE_TRACKER
  if (req.with_tracker && session_) {
    const tracker::FrameEstimate est = session_->Step(cur.frame);
    a.track.ok = est.pose_valid && est.track.state.status == tracker::TrackStatus::kOk;
    a.track.pose = est.stage_pose;
  }
#endif
  const auto t4 = Now();
  a.acquire_ms = Ms(t1 - t0).count();
  a.servo_ms = Ms(t2 - t1).count() + Ms(t4 - t3).count();
  a.dfd_ms = Ms(t3 - t2).count();
  a.servo.compute_ms = Ms(t2 - t1).count();
  a.dfd_compute_ms = a.dfd_ms;
  AdvanceTime(1e-3 * (a.servo_ms + a.dfd_ms));  // the analyses' compute is lab time; the render is not
  MarkWall();
  return a;
}

Result<Teach> SimIo::TeachHere(double depth_of_field_um) {
  ChargeCompute();
  const int avg_before = column_.frame_averaging;
  column_.frame_averaging = std::max(avg_before, o_.teach_frame_averaging);
  desired_image_ = Scan();
  column_.frame_averaging = avg_before;
  auto des = servo::DesiredImage::Make(desired_image_.frame, features_,
                                       o_.use_depth ? desired_image_.depth_um : cv::Mat());
  if (!des.ok()) return des.status();
  desired_.emplace(std::move(des).value());
  Teach t;
  bool ok = false;
  std::string why;
  t.g_desired = GOf(desired_image_.frame.image, &ok, &why);
  if (!ok) return Failed("no gradient on the desired image: " + why);
  t.desired = desired_image_.frame.image.clone();
  t.depth_of_field_um = depth_of_field_um;
  t.goal_pose = desired_image_.frame.stage_pose;
  MarkWall();
  return t;
}

Result<dfd::LearnedOptics> SimIo::LearnOptics(double half_um, int frames) {
  if (!(half_um > 0) || frames < 6) return InvalidInput("optics sweep: half_um > 0 and frames >= 6");
  std::vector<dfd::SweepImage> sweep;
  double at = 0, wd_mm = 0, pixel_um = 0;
  for (int i = 0; i < frames; ++i) {
    const double z = -half_um + 2 * half_um * i / (frames - 1);
    Pose6 d;
    d.z_um = z - at;
    if (auto p = MoveRelative(d); !p.ok()) return p.status();
    at = z;
    const sim::SimImage img = Scan();
    wd_mm = img.frame.working_distance_mm;
    pixel_um = img.frame.pixel_size_um;
    sweep.push_back({z, img.frame.image.clone()});
  }
  Pose6 back;
  back.z_um = -at;
  if (auto p = MoveRelative(back); !p.ok()) return p.status();
  return dfd::LearnOpticsFromSweep(sweep, wd_mm, pixel_um);
}

Result<Pose6> SimIo::MoveRelative(const Pose6& delta) {
  ChargeCompute();
  Vector6d landing;
  std::normal_distribution<double> n(0, 1);
  for (int k = 0; k < 6; ++k) landing[k] = stage_options_.Repeatability(k) * n(rng_);
  const stage::Transition tr =
      stage::Apply(stage::Command::MoveRelative(++command_id_, delta), stage_, stage_options_, landing);
  if (!tr.status.ok()) return tr.status;
  stage_ = tr.state;
  const std::optional<double> rest_s = stage::TimeToRest(stage_, stage_options_);
  if (!rest_s) return Failed("stage: the move has no end");
  AdvanceTime(*rest_s + 1e-9);
  if (stage_.Phase() != stage::MotionPhase::kSettled) return Failed("stage: not settled after the move");
  MarkWall();
  return Readback();
}

Status SimIo::SendVelocity(const Twist6& twist, double watchdog_s) {
  ChargeCompute();
  const stage::Transition tr =
      stage::Apply(stage::Command::Velocity(++command_id_, twist, watchdog_s), stage_, stage_options_);
  if (!tr.status.ok()) return tr.status;
  stage_ = tr.state;
  MarkWall();
  return Status::Ok();
}

Result<Pose6> SimIo::StagePose() {
  ChargeCompute();
  MarkWall();
  return Readback();
}

StopReport SimIo::StopStage(const std::string& reason) {
  ChargeCompute();
  stage_ = stage::StopMotion(stage_, stage_options_, reason).state;
  StopReport r;
  const double rest_s = stage::TimeToRest(stage_, stage_options_).value_or(0);
  AdvanceTime(rest_s + 1e-9);
  r.halt_ms = 1e3 * rest_s;
  r.rest = Readback();
  MarkWall();
  return r;
}

Status SimIo::SetServoCoarse(bool on) {
  servo_options_.coarse.enabled = on && o_.coarse_available;
  servo_state_ = {};
  return Status::Ok();
}

Status SimIo::StartTracking() {
#ifdef SEMVS_HAVE_TRACKER
  // A tracking session on the desired image (template: the central half of
  // the frame), pose in stage coordinates relative to the taught goal.
  tracker::SessionOptions tso;
  const double ppu = mic_.PixelsPerUm(column_);
  tso.tracker.method = tracker::Method::kZncc;
  tso.intrinsics = {tracker::ProjectionModel::kParallel, ppu, ppu, (column_.width - 1) * 0.5,
                    (column_.height - 1) * 0.5};
  tso.reference_depth_um = scenario_.physics.nominal_wd_mm * 1000;
  tso.camera_T_stage = tracker::SessionOptions::DefaultCameraTStage(scenario_.physics.nominal_wd_mm * 1000);
  tso.pivot_um = scenario_.pivot_um;
  tso.depth_source = tracker::DepthSource::kNone;
  if (std::string w; !tso.IsValid(&w)) return InvalidInput("tracker options: " + w);
  const int w = column_.width, h = column_.height;
  auto created = tracker::TrackingSession::Create(desired_image_.frame, cv::Rect(w / 4, h / 4, w / 2, h / 2), tso);
  if (!created.ok()) return created.status();
  session_ = std::make_unique<tracker::TrackingSession>(std::move(created).value());
  return Status::Ok();
#else
  return InvalidInput("pose law: built without the tracker");
#endif
}

}  // namespace semvs::supervisor
