// TopicsCapture (topics_capture.h): poses and frames through the stage and
// imaging services.
#include "topics_capture.h"

#include "Imaging.h"
#include "ImagingPubSubTypes.h"
#include "Stage.h"
#include "StagePubSubTypes.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"

namespace semvs::calibration {

struct TopicsCapture::Entities {
  dds::Client<msg::StageCommand, msg::StageReply> stage;
  dds::Client<msg::GrabRequest, msg::ColumnReply> grab;
  std::unique_ptr<dds::Reader<msg::Frame>> frames;
  explicit Entities(dds::Participant& p)
      : stage(p, dds::topics::kStageCommand),
        grab(p, dds::topics::kImagingGrab),
        frames(p.MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable)) {}
};

namespace {
std::chrono::milliseconds Ms(double s) { return std::chrono::milliseconds(static_cast<int64_t>(s * 1000)); }
}  // namespace

TopicsCapture::TopicsCapture(dds::Participant& participant, double move_timeout_s, double grab_timeout_s,
                             const std::atomic<bool>& cancel)
    : dds_(std::make_unique<Entities>(participant)),
      move_timeout_(Ms(move_timeout_s)),
      grab_timeout_(Ms(grab_timeout_s)),
      cancel_(cancel) {}

TopicsCapture::~TopicsCapture() = default;

Result<CapturedViews> TopicsCapture::RigViews(const std::vector<RigFieldSpec>& fields, int n_views,
                                              double rz_span_deg) {
  CapturedViews out;
  // The field is chosen from the nominal pixel size of a first frame.
  auto first = Grab();
  if (!first.ok()) return first.status();
  out.magnification = first->magnification;
  if (!(first->pixel_size_um > 0)) return Failed("frames carry no pixel size: cannot choose the rig field");
  const double nominal_px_per_um = 1.0 / first->pixel_size_um;
  auto field = ChooseRigField(fields, nominal_px_per_um, first->image.cols, first->image.rows);
  if (!field.ok()) return field.status();
  const PatternSpec full = field->Pattern();
  const PatternSpec minimum{std::max(3, full.cols - 3), std::max(3, full.rows - 2), full.square_um};
  int i = 0;
  for (const Pose6& pose : RigStagePoses(field.value(), n_views, rz_span_deg)) {
    if (cancel_) return Cancelled("calibration cancelled");
    auto frame = MoveAndGrab(pose);
    if (!frame.ok()) return frame.status();
    const std::string name = "pose " + std::to_string(i++);
    auto v = DetectChessboard(frame->image, {full}, DetectOptions{}, nominal_px_per_um, name);
    if (!v.ok()) v = DetectChessboard(frame->image, {minimum}, DetectOptions{}, nominal_px_per_um, name);
    if (v.ok()) {
      ViewObservation obs = std::move(v).value();
      obs.pattern.square_um = full.square_um;
      out.views.push_back(std::move(obs));
    } else {
      out.rejected.push_back(v.status().message());
    }
  }
  return out;
}

// The move is the commanded one (the stage's readback agrees within 1 nm).
Result<CapturedMoves> TopicsCapture::HandEyeMoves(const HandEyeCaptureOptions& cap) {
  auto first = Grab();
  if (!first.ok()) return first.status();
  if (!first->stage_pose) return Refused("hand-eye: frames carry no stage pose: the moves need a start pose");
  if (!(first->pixel_size_um > 0)) return Refused("hand-eye: frames carry no pixel size: cannot size the moves");
  CapturedMoves out;
  out.magnification = first->magnification;
  const Pose6 base = *first->stage_pose;
  const cv::Mat base_image = first->image.clone();
  double xy_um = 0, z_um = 0;
  HandEyeMoveLengths(cap, 1.0 / first->pixel_size_um, &xy_um, &z_um);
  Status status = Status::Ok();
  for (const Eigen::Vector3d& d : HandEyeMoveSet(xy_um, z_um)) {
    if (cancel_) {
      status = Cancelled("hand-eye cancelled");
      break;
    }
    Pose6 q = base;
    q.x_um += d.x();
    q.y_um += d.y();
    q.z_um += d.z();
    auto frame = MoveAndGrab(q);
    if (!frame.ok()) {
      status = frame.status();
      break;
    }
    const std::string name =
        "move (" + std::to_string(d.x()) + ", " + std::to_string(d.y()) + ", " + std::to_string(d.z()) + ") um";
    auto reg = RegisterTranslation(base_image, frame->image, cap.registration);
    if (!reg.ok()) {
      out.rejected.push_back(name + ": " + reg.status().message());
      continue;
    }
    out.moves.push_back({d, reg->shift_px, name});
  }
  auto back = MoveAndGrab(base);
  if (!status.ok()) return status;
  if (!back.ok()) return Failed("hand-eye: could not return to the start pose: " + back.status().message());
  return out;
}

// MOVE_ABSOLUTE to `pose`, wait DONE, then grab until a frame was scanned at
// that pose (imaging follows the stage state asynchronously; stage
// quantisation 1 nm, 1 µrad). A frame without a stage pose (a bridge without
// feedback) is trusted after DONE.
Result<Frame> TopicsCapture::MoveAndGrab(const Pose6& pose) {
  msg::StageCommand cmd;
  cmd.kind(msg::STAGE_MOVE_ABSOLUTE);
  cmd.target(dds::ToMsg(pose));
  uint64_t id = 0;
  auto acc = dds_->stage.Call(cmd, move_timeout_, &id);
  if (!acc.ok()) return acc.status();
  if (acc->status().code() != msg::REPLY_ACCEPTED && acc->status().code() != msg::REPLY_OK)
    return Refused("stage refused pose " + pose.ToStringDegrees() + ": " + acc->status().message());
  if (acc->phase() != msg::STAGE_REPLY_DONE) {
    auto done = dds_->stage.WaitReply(id, move_timeout_);
    if (!done.ok()) return done.status();
    if (done->phase() != msg::STAGE_REPLY_DONE)
      return Failed("stage did not reach pose " + pose.ToStringDegrees() + ": " + done->status().message());
  }
  Result<Frame> frame = Timeout("no frame");
  for (int attempt = 0; attempt < 20 && !cancel_; ++attempt) {
    frame = Grab();
    if (!frame.ok()) return frame.status();
    if (!frame->stage_pose) break;
    const Vector6d d = frame->stage_pose->AsVector() - pose.AsVector();
    if (d.head<3>().cwiseAbs().maxCoeff() < 0.01 && d.tail<3>().cwiseAbs().maxCoeff() < 1e-5) break;
  }
  return frame;
}

Result<Frame> TopicsCapture::Grab() {
  msg::GrabRequest g;
  g.count(1);
  uint64_t id = 0;
  auto rep = dds_->grab.Call(g, grab_timeout_, &id);
  if (!rep.ok()) return rep.status();
  if (rep->status().code() != msg::REPLY_OK && rep->status().code() != msg::REPLY_ACCEPTED)
    return Refused("imaging refused the grab: " + rep->status().message());
  const auto deadline = std::chrono::steady_clock::now() + grab_timeout_;
  msg::Frame m;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (!dds_->frames->WaitTake(&m, left)) break;
    if (m.request_id() == id) return dds::FromMsg(m);
  }
  return Timeout("no frame for grab request " + std::to_string(id));
}

}  // namespace semvs::calibration
