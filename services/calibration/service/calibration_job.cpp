#include "calibration_job.h"

#include "semvs/calibration/image_views.h"

namespace semvs::calibration {
namespace {

// The views of a calibration: from `images_dir`, or the rig posed by the backend.
Result<std::vector<ViewObservation>> CaptureViews(const Job& job, const JobBackend& b, Finished* f) {
  if (!job.req.images_dir.empty()) {
    DetectOptions det;
    det.allow_larger = false;
    auto iv = LoadImageViews(job.req.images_dir, "", {*job.pattern}, det);
    if (!iv.ok()) return iv.status();
    f->rejected = iv->rejected;
    return iv->views;
  }
  if (b.sim) {
    SimCaptureOptions cap;
    cap.views = job.views;
    cap.seed = b.scenario->seed;
    cap.rz_span_deg = b.rz_span_deg;
    auto c = CaptureRigViews(*b.microscope, b.scenario->column, cap);
    if (!c.ok()) return c.status();
    f->rejected = c->rejected;
    f->magnification = b.scenario->column.magnification;
    return c->views;
  }
  auto c = b.topics->RigViews(RigFields(*b.scenario), job.views, b.rz_span_deg);
  if (!c.ok()) return c.status();
  f->rejected = c->rejected;
  f->magnification = c->magnification;
  return c->views;
}

// Hand-eye moves from the backend (sim: from the hand-eye scene's goal pose,
// rendered in-process), then the estimate.
Status RunHandEye(const JobBackend& b, Finished* f) {
  std::vector<HandEyeMove> moves;
  if (b.sim) {
    HandEyeCaptureOptions cap = b.hand_eye;
    cap.seed = b.hand_eye_scene->seed;
    auto c = CaptureHandEyeMoves(*b.hand_eye_microscope, b.hand_eye_scene->column, b.hand_eye_scene->goal_pose, cap);
    if (!c.ok()) return c.status();
    f->rejected = c->rejected;
    f->magnification = b.hand_eye_scene->column.magnification;
    moves = c->moves;
  } else {
    auto c = b.topics->HandEyeMoves(b.hand_eye);
    if (!c.ok()) return c.status();
    f->rejected = c->rejected;
    f->magnification = c->magnification;
    moves = c->moves;
  }
  auto r = EstimateHandEye(moves);
  if (!r.ok()) return r.status();
  f->hand_eye_result = std::move(r).value();
  return Status::Ok();
}

}  // namespace

Finished RunJob(const Job& job, const JobBackend& backend) {
  Finished f;
  f.hand_eye = job.req.hand_eye;
  try {
    if (job.req.hand_eye) {
      f.status = RunHandEye(backend, &f);
      return f;
    }
    auto views = CaptureViews(job, backend, &f);
    if (!views.ok()) {
      f.status = views.status();
      return f;
    }
    auto r = Calibrate(views.value(), job.options);
    if (!r.ok()) {
      f.status = r.status();
      return f;
    }
    f.result = std::move(r).value();
    f.status = Status::Ok();
  } catch (const std::exception& e) {
    f.status = Failed(e.what());
  }
  return f;
}

}  // namespace semvs::calibration
