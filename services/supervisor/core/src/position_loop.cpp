#include "semvs/supervisor/position_loop.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <optional>

#include <opencv2/core.hpp>

#include "semvs/stage/motion.h"

namespace semvs::supervisor {

bool ParseMode(const std::string& text, Mode* mode) {
  if (text == "step") *mode = Mode::kStep;
  else if (text == "continuous") *mode = Mode::kContinuous;
  else return false;
  return true;
}
const char* ToString(Mode m) { return m == Mode::kStep ? "step" : "continuous"; }

bool ParseLaw(const std::string& text, Law* law) {
  if (text == "hybrid") *law = Law::kHybrid;
  else if (text == "pose") *law = Law::kPose;
  else return false;
  return true;
}
const char* ToString(Law l) { return l == Law::kHybrid ? "hybrid" : "pose"; }

std::string HaltText(const StopReport& r) {
  if (r.halt_ms < 0) return "stage stop sent, but no stage state after it within 2 s (stage lost?)";
  char buf[96];
  std::snprintf(buf, sizeof buf, "stage stopped in %.1f ms (its state after the stop)", r.halt_ms);
  return buf;
}

bool PositionOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (!hybrid.IsValid(why)) return false;
  for (int k = 0; k < 6; ++k)
    if (!(max_rates[k] > 0) || !std::isfinite(max_rates[k])) return fail("max_rates must be positive and finite");
  if (!(velocity_timeout_periods >= 1) || !std::isfinite(velocity_timeout_periods))
    return fail("velocity_timeout_periods must be >= 1");
  if (!(min_watchdog_s > 0) || !(max_watchdog_s >= min_watchdog_s) || !std::isfinite(max_watchdog_s))
    return fail("watchdog bounds must satisfy 0 < min_watchdog_s <= max_watchdog_s");
  if (!(period_smoothing > 0 && period_smoothing <= 1)) return fail("period_smoothing must be in (0, 1]");
  if (!(pose_gain > 0 && pose_gain <= 1)) return fail("pose_gain must be in (0, 1]");
  if (snapshot_every < -1) return fail("snapshot_every must be -1, 0 or a period");
  if (start_offset && !start_offset->AsVector().allFinite()) return fail("start_offset must be finite");
  return true;
}

bool GPeakOptions::IsValid(std::string* why) const {
  if (!(step_fraction > 0 && step_fraction <= 1) || frames < 1 || attempts < 1 ||
      !(max_brightness_change > 0 && max_brightness_change < 1)) {
    if (why) *why = "G peak teach: step_fraction in (0, 1], frames >= 1, attempts >= 1, max_brightness_change in (0, 1)";
    return false;
  }
  return true;
}

double RateLimitScale(const Vector6d& rates, const Vector6d& max_rates) {
  double scale = 1;
  for (int k = 0; k < 6; ++k)
    if (std::abs(rates[k]) > max_rates[k]) scale = std::min(scale, max_rates[k] / std::abs(rates[k]));
  return scale;
}

VelocityCommand ContinuousVelocity(const Pose6& frame_pose, const Pose6& stage_now, const Vector6d& step,
                                   double period_s, const PositionOptions& o) {
  // The velocity acts from about the next frame on, so between frame k and
  // k+1 the stage still runs the velocity of frame k−1. With the plain
  // step / T that is one period of delay, e_{k+1} = e_k − λ e_{k−1}: the
  // depth stage's "go to z" steps (λ = 1) then oscillate undamped.
  // Compensated, the displacement is aimed at frame pose + step from where
  // the stage is now: each target is reached one frame later.
  VelocityCommand v;
  const Pose6& at = o.latency_compensation ? stage_now : frame_pose;
  const Vector6d move = o.latency_compensation ? Vector6d(frame_pose.AsVector() + step - stage_now.AsVector()) : step;
  v.coord_rates = move / period_s;
  v.scale = RateLimitScale(v.coord_rates, o.max_rates);
  v.coord_rates *= v.scale;
  v.twist = stage::TwistFromCoordRates(v.coord_rates, stage::ToCoords(at));
  v.watchdog_s = std::clamp(o.velocity_timeout_periods * period_s, o.min_watchdog_s, o.max_watchdog_s);
  return v;
}

Pose6 MidScanPose(const Pose6& scan_start, const Vector6d& rates_in_force, double scan_s) {
  return Pose6::FromVector(scan_start.AsVector() + 0.5 * scan_s * rates_in_force);
}

Observation MakeObservation(const Acquired& a, const Teach& teach, const ObservationContext& ctx) {
  Observation obs;
  obs.g = a.g_ok ? a.g : 0;
  obs.g_desired = teach.g_desired;
  obs.error_mean_abs = a.servo.error_mean_abs;
  obs.intensity_valid = a.servo.ok;
  obs.intensity_twist = a.servo.ok ? a.servo.twist : Twist6::Zero();
  obs.period_s = a.servo.period_s;
  obs.dofs_pending = a.servo.dofs_pending;
  obs.mean_grey = a.image.empty() ? 0.0 : cv::mean(a.image)[0];
  if (ctx.z_measured_um) obs.z_measured_um = *ctx.z_measured_um;
  if (ctx.law != Law::kPose || ctx.stage == Stage::kDepth) return obs;
  // Pose law: a coarse servo step is a one-shot relocation, taken as is; the
  // track replaces the twist otherwise (PoseLawStep's period is 1 s).
  if (a.servo.ok && a.servo.phase == ServoPhase::kCoarse) return obs;
  obs.intensity_valid = ctx.tracking && a.track.ok && ctx.goal_pose.has_value();
  obs.intensity_twist =
      obs.intensity_valid ? PoseLawStep(a.track.pose, *ctx.goal_pose, ctx.pose_gain) : Twist6::Zero();
  obs.period_s = 1.0;
  return obs;
}

namespace {

using Ms = std::chrono::duration<double, std::milli>;

// The run's explicit state between iterations.
struct Loop {
  PositionIo& io;
  const PositionOptions& o;
  const Teach& teach;
  HybridOptions ho;
  HybridState hs;
  std::optional<Pose6> settled;       // step mode: where the last move settled
  std::optional<double> z_start_um;   // continuous: z of the first frame
  double period_s = 0;                // continuous: measured loop period
  std::optional<double> last_frame_s;
  bool tracking = false;
  bool coarse_passed = false;         // pose law: the servo's coarse steps are over
  bool streaming = false;             // a velocity may be in force
  Vector6d rates_in_force = Vector6d::Zero();  // continuous: the last commanded coordinate rates
  std::optional<Pose6> last_frame_pose;
  double compute_sum_ms = 0;
  RunSummary sum;
};

bool Continuous(const Loop& l) { return l.o.mode == Mode::kContinuous; }

// Ends the run with `st`: stage stopped, the stop's outcome in the message.
Status Fail(Loop& l, const Status& st) {
  const StopReport r = l.io.StopStage(st.message());
  l.streaming = false;
  return Status(st.code(), st.message() + "; " + HaltText(r));
}

Status Prepare(Loop& l) {
  // No coarse alignment while z is searched: the blurred image would mislead it.
  if (Status s = l.io.SetServoCoarse(false); !s.ok()) return s;
  if (!l.o.start_offset) return Status::Ok();
  l.io.Publish({"move-to-start", 0, nullptr, "moving to the start offset"});
  // The offset is from the goal (the stage readback at the teach), wherever
  // the stage is now: after a run that ended away from the goal (a fault, a
  // limit) a move by the offset from there would start further off each
  // time. Without a goal pose: from here.
  Pose6 delta = *l.o.start_offset;
  if (l.teach.goal_pose) {
    auto now = l.io.StagePose();
    if (!now.ok()) return now.status();
    delta = Pose6::FromVector(l.teach.goal_pose->AsVector() + l.o.start_offset->AsVector() - now->AsVector());
  }
  auto p = l.io.MoveRelative(delta);
  if (!p.ok()) return p.status();
  l.settled = *p;
  return Status::Ok();
}

// Continuous mode: the frame's z relative to the run's first frame, and the
// loop period (frame to frame, smoothed; the first iteration's own duration
// until a second frame gives a measurement, see Actuate).
Status TrackTiming(Loop& l, const Acquired& a, double frame_start_s, std::optional<double>* z_measured,
                   std::optional<Pose6>* mid) {
  if (!Continuous(l)) return Status::Ok();
  if (!a.stage_pose) return InvalidInput("continuous mode needs frames that carry the stage pose");
  *mid = MidScanPose(*a.stage_pose, l.rates_in_force, a.scan_s);
  if (!l.z_start_um) l.z_start_um = (*mid)->z_um;
  *z_measured = (*mid)->z_um - *l.z_start_um;
  if (l.last_frame_s) l.period_s += l.o.period_smoothing * ((frame_start_s - *l.last_frame_s) - l.period_s);
  l.last_frame_s = frame_start_s;
  return Status::Ok();
}

void Record(Loop& l, int it, Stage before, const Acquired& a, const Observation& obs, const HybridCommand& cmd,
            double supervisor_ms) {
  IterationRecord rec;
  rec.iteration = it;
  rec.stage = ToString(before);
  if (l.teach.goal_pose && a.stage_pose)
    rec.error = Pose6::FromVector(a.stage_pose->AsVector() - l.teach.goal_pose->AsVector());
  rec.step = cmd.step;
  rec.error_mean_abs = obs.error_mean_abs;
  rec.g = obs.g;
  rec.g_desired = obs.g_desired;
  rec.condition_number = a.servo.condition_number;
  rec.acquire_ms = a.acquire_ms;
  rec.frame_path_ms = a.servo.frame_path_ms;
  rec.servo_ms = a.servo_ms;
  rec.dfd_ms = a.dfd_ms;
  rec.supervisor_ms = supervisor_ms;
  rec.servo_compute_ms = a.servo.compute_ms;
  rec.dfd_compute_ms = a.dfd_compute_ms;
  rec.frame_receipt_ms = a.frame_receipt_ms;
  l.compute_sum_ms += rec.servo_ms + rec.dfd_ms + rec.supervisor_ms;
  if (it == 0) l.sum.initial = a.image.clone();
  const int every = l.o.snapshot_every;
  const bool snap = every > 0 ? it % every == 0 : every < 0 && (it & (it - 1)) == 0;
  if (every != 0 && (it == 0 || snap || cmd.done) && !l.teach.desired.empty() &&
      a.image.size() == l.teach.desired.size()) {
    cv::Mat diff;
    cv::absdiff(a.image, l.teach.desired, diff);
    l.sum.error_images.emplace_back(it, diff);
  }
  if (l.sum.stages.empty() || l.sum.stages.back().stage != before) l.sum.stages.push_back({before, it});
  l.sum.history.push_back(rec);
}

// The record's frame → command latency, just before the command goes out.
void MarkCommand(Loop& l, const Acquired& a) {
  if (a.frame_stamp_s >= 0 && !l.sum.history.empty())
    l.sum.history.back().frame_to_command_ms = 1e3 * (l.io.NowS() - a.frame_stamp_s);
}

// Applies the step: a relative move (step mode, or a coarse relocation in
// continuous mode — a rate-limited velocity would not reach it before the
// next frame's fine step replaced the target), else a velocity.
Status Actuate(Loop& l, const Acquired& a, const std::optional<Pose6>& mid, const HybridCommand& cmd,
               double frame_start_s) {
  const bool coarse_step = a.servo.ok && a.servo.phase == ServoPhase::kCoarse && l.hs.stage != Stage::kDepth;
  if (!Continuous(l) || coarse_step) {
    if (Continuous(l) && l.streaming) {
      l.io.StopStage("coarse step: point-to-point move");
      l.streaming = false;
      l.rates_in_force.setZero();
    }
    MarkCommand(l, a);
    auto p = l.io.MoveRelative(Pose6::FromVector(cmd.step));
    if (!p.ok()) return p.status();
    l.settled = *p;
    return Status::Ok();
  }
  if (l.period_s <= 0) l.period_s = std::max(l.io.NowS() - frame_start_s, 1e-3);
  Pose6 now = *mid;
  if (l.o.latency_compensation) {
    auto p = l.io.StagePose();
    if (!p.ok()) return p.status();
    now = *p;
  }
  const VelocityCommand v = ContinuousVelocity(*mid, now, cmd.step, l.period_s, l.o);
  l.rates_in_force = v.coord_rates;
  l.streaming = true;  // from the send on: a refusal may still follow a motion in force
  MarkCommand(l, a);
  return l.io.SendVelocity(v.twist, v.watchdog_s);
}

// One frame through the law. `done` once the law has stopped.
Status Iterate(Loop& l, int it, bool* done) {
  if (Status s = l.io.Check(); !s.ok()) return s;
  const double frame_start_s = l.io.NowS();
  if (l.o.law == Law::kPose && !l.tracking && l.hs.stage != Stage::kDepth && l.coarse_passed) {
    if (Status s = l.io.StartTracking(); !s.ok()) return s;
    l.tracking = true;
  }
  // Continuous: the stage moves under the beam; the frame's own pose is
  // what the law and the record use, so no stale-pose re-grab.
  auto acq = l.io.Acquire({Continuous(l) ? std::nullopt : l.settled, true, l.tracking});
  if (!acq.ok()) return acq.status();
  const Acquired& a = *acq;
  const auto t0 = std::chrono::steady_clock::now();
  ObservationContext ctx{l.hs.stage, l.o.law, l.tracking, l.o.pose_gain, l.teach.goal_pose, std::nullopt};
  std::optional<Pose6> mid;  // continuous: the pose the image shows
  if (Status s = TrackTiming(l, a, frame_start_s, &ctx.z_measured_um, &mid); !s.ok()) return s;
  if (l.o.law == Law::kPose && l.hs.stage != Stage::kDepth &&
      !(a.servo.ok && a.servo.phase == ServoPhase::kCoarse))
    l.coarse_passed = true;
  const Observation obs = MakeObservation(a, l.teach, ctx);
  const Stage before = l.hs.stage;
  const HybridCommand cmd = HybridStep(obs, l.hs, l.ho);
  l.hs = cmd.next;
  if (a.stage_pose) l.last_frame_pose = a.stage_pose;
  Record(l, it, before, a, obs, cmd, Ms(std::chrono::steady_clock::now() - t0).count());
  *done = cmd.done;
  // The iteration's status goes out once its command has (it carries frame → command).
  const auto publish = [&] { l.io.Publish({ToString(before), it, &l.sum.history.back(), cmd.event}); };
  if (cmd.done) {
    publish();
    return Status::Ok();
  }
  Status s = Status::Ok();
  // The in-plane stages begin: the coarse alignment may run from now on.
  if (before == Stage::kDepth && l.hs.stage != Stage::kDepth) s = l.io.SetServoCoarse(l.o.coarse);
  if (s.ok()) s = Actuate(l, a, mid, cmd, frame_start_s);
  publish();
  return s;
}

void Finish(Loop& l) {
  RunSummary& s = l.sum;
  s.outcome = l.hs.stage;
  s.converged = l.hs.stage == Stage::kConverged;
  s.iterations = static_cast<int>(s.history.size());
  s.stages.push_back({l.hs.stage, s.iterations});
  s.compute_ms_mean = s.iterations ? l.compute_sum_ms / s.iterations : 0;
  s.final_pose = l.last_frame_pose;
  if (Continuous(l)) {
    // The stage was still moving at the last velocity: bring it to rest and
    // report where it rests, not where the last frame saw it.
    s.rest = l.io.StopStage("continuous run ended");
    l.streaming = false;
    if (s.rest.rest) s.final_pose = s.rest.rest;
    s.period_s = l.period_s;
  }
  if (s.final_pose && l.teach.goal_pose)
    s.final_error = Pose6::FromVector(s.final_pose->AsVector() - l.teach.goal_pose->AsVector());
}

}  // namespace

Result<RunSummary> RunPosition(PositionIo& io, const PositionOptions& options, const Teach& teach) {
  Loop l{io, options, teach};
  l.ho = options.hybrid;
  l.coarse_passed = !options.coarse;
  l.ho.depth_of_field_um = teach.depth_of_field_um;
  l.ho.g_peak_offset_um = teach.g_peak_offset_um;
  if (std::string why; !options.IsValid(&why) || !l.ho.IsValid(&why))
    return InvalidInput("position options (depth of field " + std::to_string(l.ho.depth_of_field_um) + " um): " + why);
  if (options.law == Law::kPose && !teach.goal_pose)
    return InvalidInput("pose law: the taught frame carries no stage pose");
  if (Status s = Prepare(l); !s.ok()) return Fail(l, s);
  bool done = false;
  for (int it = 0; !done; ++it) {
    // HybridStep ends the run at ho.max_iterations; this only guards its contract.
    if (it > l.ho.max_iterations) return Fail(l, Failed("the law ran past its iteration limit"));
    if (Status s = Iterate(l, it, &done); !s.ok()) return Fail(l, s);
  }
  Finish(l);
  return std::move(l.sum);
}

namespace {

// Back to the goal after the G samples (`at`: the z offset the stage is at).
Status BackToGoal(PositionIo& io, double at) {
  if (at == 0) return Status::Ok();
  Pose6 back;
  back.z_um = -at;
  auto p = io.MoveRelative(back);
  return p.ok() ? Status::Ok() : p.status();
}

// One sweep of G at z = −2h … 2h about the goal, `passes` passes up and down
// alternately (−2h … 2h, 2h … −2h, …) one frame per z per pass, so that a
// G drifting linearly in time (brightness wander, charging) weighs every z
// alike and leaves the vertex where it is; the stage ends back at the goal.
// Defocus keeps a frame's mean grey level, a brightness change does not: the
// largest change of the mean between consecutive frames tells whether G was
// read under one brightness.
struct GSweep {
  std::deque<ZSample> samples;
  double brightness_change = 0;  // max |Δ mean| / mean between consecutive frames
  std::string failure;           // why G could not be read (the sweep is unusable)
};

Result<GSweep> SweepG(PositionIo& io, double h, int passes) {
  GSweep out;
  std::array<ZSample, 5> sum{};
  double at = 0, last_mean = 0;
  for (int pass = 0; pass < passes && out.failure.empty(); ++pass) {
    for (int k = 0; k < 5 && out.failure.empty(); ++k) {
      const int i = pass % 2 == 0 ? k - 2 : 2 - k;
      Pose6 d;
      d.z_um = i * h - at;
      auto pose = io.MoveRelative(d);
      if (!pose.ok()) return pose.status();
      at = i * h;
      auto a = io.Acquire({*pose, false, false});
      if (!a.ok()) {
        // A lost service or an abort fails the teach; an unanswered frame does not.
        if (Status c = io.Check(); !c.ok()) return c;
        out.failure = a.status().message();
      } else if (!a->g_ok) {
        out.failure = "dfd: " + a->g_message;
      } else {
        sum[i + 2] = {at, sum[i + 2].g + a->g, sum[i + 2].count + 1};
        const double mean = a->image.empty() ? 0.0 : cv::mean(a->image)[0];
        if (last_mean > 0 && mean > 0)
          out.brightness_change = std::max(out.brightness_change, std::abs(mean - last_mean) / last_mean);
        last_mean = mean;
      }
    }
  }
  if (Status s = BackToGoal(io, at); !s.ok()) return s;
  for (const ZSample& z : sum)
    if (z.count > 0) out.samples.push_back({z.z_um, z.g / z.count, z.count});
  return out;
}

}  // namespace

Result<GPeak> MeasureGPeak(PositionIo& io, double depth_of_field_um, const GPeakOptions& options) {
  if (std::string why; !options.IsValid(&why)) return InvalidInput(why);
  if (!(depth_of_field_um > 0)) return InvalidInput("G peak teach: the depth of field must be positive");
  const double h = options.step_fraction * depth_of_field_um;
  std::optional<GSweep> best;
  GPeak out;
  for (int attempt = 1; attempt <= options.attempts; ++attempt) {
    io.Publish({"teach", 0, nullptr,
                attempt == 1 ? "measuring G about the goal"
                             : "the brightness changed during the G sweep: measuring again"});
    auto sweep = SweepG(io, h, options.frames);
    if (!sweep.ok()) return sweep.status();
    if (!sweep->failure.empty()) {
      out.why = sweep->failure;
      return out;
    }
    out.sweeps = attempt;
    if (!best || sweep->brightness_change < best->brightness_change) best = std::move(*sweep);
    if (best->brightness_change <= options.max_brightness_change) break;
  }
  out.brightness_change = best->brightness_change;
  auto off = TeachGPeak(best->samples);
  out.measured = off.ok();
  if (off.ok()) out.offset_um = *off;
  else out.why = off.status().message();
  return out;
}

}  // namespace semvs::supervisor
