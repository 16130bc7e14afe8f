// semvs-tracker: the template tracking service, a thin DDS adapter around
// semvs::tracker::TrackingSession (services/tracker/core). A request sets
// the template (ROI of the latest frame, method, warp); every following
// frame gives one TrackerState with the frame id, warp, sigma, pose with
// uncertainty, quality and ok/lost. Intrinsics come from the latest
// calibration result (transient local); depth from the dfd estimates of the
// same frame, when the dfd service runs. Topics: docs/tracker.md.
#include <cmath>
#include <map>
#include <memory>
#include <optional>

#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/dds/writer_binding.h"
#include "semvs/tracker/session.h"
#include "tracker_msg.h"
#include "tracker_options.h"

namespace semvs::tracker {
namespace {

using TrackerServer = dds::Server<msg::TrackerRequest, msg::TrackerReply>;

class TrackerService : public dds::ManagedService {
 public:
  TrackerService() : ManagedService("tracker") {}

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    options_ = ServiceOptionTable().Parse(config);  // an InputError becomes InvalidInput in ManagedService::Configure
    dds_ = std::make_unique<DdsEntities>();
    dds_->calibration = participant().MakeReader<msg::CalibrationResult>(dds::topics::kCalibrationResult,
                                                                    dds::qos::kState);
    dds_->dfd = participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate, dds::qos::kImageReliable);
    dds_->states = participant().MakeWriter<msg::TrackerState>(dds::topics::kTrackerState, dds::qos::kImageReliable);
    dds_->frames = std::make_unique<dds::FrameInput>(
        participant(), dispatcher(), frame_transport(), [this](const dds::FrameRef& f) { OnFrame(f); },
        [this](const std::string& why) { ReportBadFrame(why); });
    // Frames only from imaging's process (writer_binding.h); lenient until
    // imaging's health is seen, so a test peer without health still feeds it.
    dds_->health = std::make_unique<dds::HealthMonitor>(participant());
    dds_->imaging = std::make_unique<dds::WriterBinding>(*dds_->health, "imaging", "imaging frames", false);
    dds_->frames->TrustOnly(dds_->imaging.get());
    dispatcher().On<msg::CalibrationResult>(
        *dds_->calibration, [this](const msg::CalibrationResult& m, const dds::SampleInfo&) { OnCalibration(m); });
    dds_->dfd_from = std::make_unique<dds::WriterBinding>(*dds_->health, "dfd", "dfd estimates", false);
    dispatcher().On<msg::SharpnessEstimate>(*dds_->dfd, [this](const msg::SharpnessEstimate& m, const dds::SampleInfo& i) {
      if (dds_->dfd_from->Accept(i)) OnDepth(m);
    });
    dds_->server = std::make_unique<TrackerServer>(
        participant(), dispatcher(), dds::topics::kTrackerRequest,
        [this](const msg::TrackerRequest& r, msg::TrackerReply* rep) { OnRequest(r, rep); });
    return Status::Ok();
  }
  void OnDeactivate() override { session_.reset(); }
  void OnShutdown() override {
    dds_.reset();
  }

 private:
  void OnCalibration(const msg::CalibrationResult& m) {
    auto k = IntrinsicsFromMsg(m);
    if (!k.ok()) return ReportError("ignored calibration result: " + k.status().message());
    if (!k->has_value()) return;
    calibration_intrinsics_ = **k;
    spdlog::info("calibration: {} px={} py={} u0={} v0={}", m.model(), (*k)->px, (*k)->py, (*k)->u0, (*k)->v0);
  }

  void OnDepth(const msg::SharpnessEstimate& m) {
    auto d = DepthFromMsg(m);
    if (!d) return;
    depth_by_seq_[m.frame_seq()] = *d;
    while (depth_by_seq_.size() > 64) depth_by_seq_.erase(depth_by_seq_.begin());
  }

  CameraIntrinsics IntrinsicsFor(const Frame& f) const {
    if (calibration_intrinsics_) return *calibration_intrinsics_;
    // No calibration yet: the frame's own pixel size, centre principal point.
    const double p = f.pixel_size_um > 0 ? 1.0 / f.pixel_size_um : 1.0;
    return {ProjectionModel::kParallel, p, p, (f.image.cols - 1) * 0.5, (f.image.rows - 1) * 0.5};
  }

  void OnRequest(const msg::TrackerRequest& m, msg::TrackerReply* rep) {
    const TemplateRequest r = FromMsg(m);
    SEMVS_THROW_UNLESS(r.reference || last_frame_.has_value(), "no frame received yet: cannot cut a template");
    const Frame& ref = r.reference ? *r.reference : *last_frame_;
    SessionOptions so;
    so.tracker.method = r.method;
    so.tracker.warp = r.warp;
    so.tracker.pyramid_levels = options_.pyramid_levels;
    so.tracker.min_quality = options_.min_quality;
    so.tilt_prior_std_rad = options_.tilt_prior_std_deg * kDegToRad;
    so.intrinsics = IntrinsicsFor(ref);
    so.reference_depth_um = options_.nominal_wd_mm * 1000;
    so.camera_T_stage = SessionOptions::DefaultCameraTStage(so.reference_depth_um);
    so.depth_source = DepthSource::kNone;  // depth arrives from the dfd service
    auto s = TrackingSession::Create(ref, r.roi, so);
    SEMVS_THROW_UNLESS(s.ok(), s.status().message());
    session_ = std::make_unique<TrackingSession>(std::move(s).value());
    warp_ = r.warp;
    rep->status().code(msg::REPLY_OK);
    rep->status().message("template " + std::to_string(r.roi.width) + "x" + std::to_string(r.roi.height) +
                          " cut from frame " + std::to_string(ref.seq) + (r.reference ? " (given)" : "") + "; method " +
                          ToString(r.method) + ", warp " + ToString(r.warp));
    spdlog::info("template set: {} {} roi {},{} {}x{} on frame {}", ToString(r.method), ToString(r.warp), r.roi.x,
                 r.roi.y, r.roi.width, r.roi.height, ref.seq);
  }

  // `ref.frame` may view a loaned sample: the last frame is Keep()-copied.
  void OnFrame(const dds::FrameRef& ref) {
    const Frame* f = &ref.frame;
    if (!session_) {
      last_frame_ = ref.Keep();
      return;
    }
    std::optional<std::pair<double, double>> depth;
    if (options_.use_dfd_depth) {
      auto it = depth_by_seq_.find(f->seq);
      if (it != depth_by_seq_.end()) depth = it->second;
    }
    FrameEstimate e;
    try {
      e = session_->Step(*f, depth);
    } catch (const InputError& err) {
      ReportError(std::string("frame refused: ") + err.what());
      last_frame_ = ref.Keep();
      return;
    }
    const msg::TrackerState s = ToMsg(e, warp_, ++published_, f->seq);
    dds_->states->Write(s);
    last_frame_ = ref.Keep();
  }

  ServiceOptions options_;
  // Every DDS entity of the adapter, made in OnConfigure, dropped at once (reverse order) in OnShutdown.
  struct DdsEntities {
    // Declared first, destroyed last: the frame input consults the binding.
    std::unique_ptr<dds::HealthMonitor> health;
    std::unique_ptr<dds::WriterBinding> imaging;
    std::unique_ptr<dds::WriterBinding> dfd_from;
    std::unique_ptr<dds::FrameInput> frames;
    std::unique_ptr<dds::Reader<msg::CalibrationResult>> calibration;
    std::unique_ptr<dds::Reader<msg::SharpnessEstimate>> dfd;
    std::unique_ptr<dds::Writer<msg::TrackerState>> states;
    std::unique_ptr<TrackerServer> server;
  };
  std::unique_ptr<DdsEntities> dds_;
  std::unique_ptr<TrackingSession> session_;
  std::optional<Frame> last_frame_;
  std::optional<CameraIntrinsics> calibration_intrinsics_;
  std::map<uint64_t, std::pair<double, double>> depth_by_seq_;
  WarpKind warp_ = WarpKind::kRigid;
  uint64_t published_ = 0;
};

}  // namespace
}  // namespace semvs::tracker

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "tracker", "template tracking and pose service",
                                 [] { return std::make_unique<semvs::tracker::TrackerService>(); },
                                 semvs::tracker::ServiceOptionTable().Help());
}
