// semvs-bridge-camera: a GenICam / GigE Vision camera (through Aravis) as the
// imaging service. It serves exactly the topics of semvs-imaging and reports
// health under the name "imaging", so nothing downstream can tell it from the
// simulator (docs/bridges.md):
//
//  - rt/semvs/imaging/grab (GrabRequest / ColumnReply): ACCEPTED at once, then
//    `count` frames with request_id = the request's id (step mode: one
//    single-frame exposure each; streaming: the next frames of the stream),
//    then OK; ERROR with the reason when the camera is not connected or a
//    grab fails; REFUSED for a bad count.
//  - rt/semvs/imaging/command (ColumnCommand / ColumnReply): SET_STREAMING
//    (0/1), SET_DWELL_TIME = the exposure in us (refused outside the
//    camera's range, which the message names); magnification and working
//    distance are the lens's (options), refused; SET_AVERAGING only 1.
//  - rt/semvs/imaging/frame (Frame): mono8/mono16 from Mono8/Mono16, stamped
//    with the camera's timestamp (on the host's epoch), with the stage pose
//    of the stage state nearest that stamp when a stage is on the domain.
//  - rt/semvs/imaging/state (ColumnState, transient local): on every change.
//  - health "imaging": OK with the frame/loss counters; ERROR while the
//    camera is lost (grabs get an error), OK again once it is reopened.
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <optional>
#include <memory>
#include <sstream>
#include <thread>

#include "aravis_camera.h"
#include "semvs/bridges/camera/options.h"
#include "semvs/bridges/camera/worker.h"
#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/signals.h"
#include "semvs/dds/topics.h"

namespace semvs::bridges::camera {
namespace {

using SteadyClock = std::chrono::steady_clock;

class CameraBridgeService : public dds::ManagedService {
 public:
  CameraBridgeService() : ManagedService("imaging") {}

  void AddCliOptions(CLI::App& app) override {
    app.add_option("--camera", cli_camera_, "camera id (Aravis id, serial or IPv4 address; overrides camera_id)");
  }

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    options_ = ReadBridgeOptions(config);
    if (!cli_camera_.empty()) options_.camera_id = cli_camera_;
    std::string why;
    if (!options_.IsValid(&why)) return InvalidInput(why);
    encoding_ = *EncodingOf(options_.settings.pixel_format);

    opener_ = std::make_unique<AravisOpener>();
    Result<std::unique_ptr<CameraDevice>> device = OpenWithin(options_.connect_timeout_s);
    if (!device.ok()) return device.status();
    CameraLimits limits;
    CameraSettings actual;
    if (Status s = PrepareCamera(**device, options_.settings, &limits, &actual); !s.ok())
      return s.code() == StatusCode::kInvalidInput ? InvalidInput("camera " + (*device)->Info().id + ": " + s.message())
                                                    : s;
    const CameraInfo info = (*device)->Info();
    MakeEntities();
    worker_ = std::make_unique<CameraWorker>(options_, *opener_, std::move(device).value(), limits, actual, Events());
    dispatcher().Every(std::chrono::milliseconds(static_cast<int>(options_.health_period_s * 1000)),
                       [this] { PublishHealth(true); }, "health");
    PublishState();
    spdlog::info("bridge-camera: {} {} {} (id {}), {} {}x{}+{}+{}, exposure {} us, {}", info.vendor, info.model,
                 info.serial, info.id, actual.pixel_format, actual.roi.width, actual.roi.height, actual.roi.x,
                 actual.roi.y, actual.exposure_us, options_.streaming ? "streaming" : "step mode");
    return Status::Ok();
  }

  Status OnActivate() override {
    PublishHealth(true);
    return Status::Ok();
  }

  void OnDeactivate() override { worker_.reset(); }  // stops acquisition, closes the camera

  void OnShutdown() override {
    worker_.reset();
    dds_.reset();
  }

 private:
  Result<std::unique_ptr<CameraDevice>> OpenWithin(double timeout_s) {
    const auto deadline = SteadyClock::now() + std::chrono::duration<double>(timeout_s);
    while (true) {
      Result<std::unique_ptr<CameraDevice>> d = opener_->Open(options_.camera_id);
      if (d.ok() || SteadyClock::now() >= deadline || dds::TerminationRequested()) return d;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));  // retry period, not a synchronisation
    }
  }

  void MakeEntities() {
    dds_ = std::make_unique<DdsEntities>();
    dds_->frames = participant().MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    if (options_.publish_image_raw)
      dds_->raw = participant().MakeWriter<sensor_msgs::msg::Image>(dds::topics::kImagingImageRaw, dds::qos::kImageStream);
    dds_->state = participant().MakeWriter<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
    if (options_.follow_stage) {
      dds_->stage = participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
      dispatcher().On<msg::StageState>(*dds_->stage, [this](const msg::StageState& s, const dds::SampleInfo&) {
        if (s.device_id() != options_.device_id) return;
        poses_.push_back({dds::ToSeconds(s.header().stamp()), dds::FromMsg(s.pose())});
        while (poses_.size() > 256) poses_.pop_front();
      });
    }
    dds_->commands = std::make_unique<dds::Server<msg::ColumnCommand, msg::ColumnReply>>(
        participant(), dispatcher(), dds::topics::kImagingCommand,
        [this](const msg::ColumnCommand& req, msg::ColumnReply* rep) { OnCommand(req, rep); });
    dds_->grabs = std::make_unique<dds::Server<msg::GrabRequest, msg::ColumnReply>>(
        participant(), dispatcher(), dds::topics::kImagingGrab,
        [this](const msg::GrabRequest& req, msg::ColumnReply* rep) { OnGrab(req, rep); });
  }

  // Worker callbacks run on its thread: hand everything to the dispatcher.
  WorkerEvents Events() {
    WorkerEvents e;
    e.on_frame = [this](const BridgeFrame& f) { dispatcher().Post([this, f] { PublishFrame(f); }); };
    e.on_grab_done = [this](uint64_t id, const Status& s) { dispatcher().Post([this, id, s] { FinishGrab(id, s); }); };
    e.on_state = [this] {
      dispatcher().Post([this] {
        PublishState();
        PublishHealth(false);
      });
    };
    return e;
  }

  msg::ColumnState State(const WorkerStatus& w) {
    msg::ColumnState m;
    m.header().stamp(dds::NowTime());
    m.header().frame_id("camera");
    m.header().seq(state_seq_);
    m.magnification(options_.magnification);
    m.working_distance_mm(options_.working_distance_mm);
    m.dwell_time_us(w.settings.exposure_us);  // a camera pixel integrates for the exposure time
    m.probe_current_pa(0);
    m.frame_averaging(1);
    m.width(static_cast<uint32_t>(w.settings.roi.width));
    m.height(static_cast<uint32_t>(w.settings.roi.height));
    m.pixel_size_um(options_.PixelSizeUm());
    m.projection(options_.projection == "parallel" ? msg::PROJECTION_PARALLEL : msg::PROJECTION_PERSPECTIVE);
    m.streaming(w.streaming);
    m.frame_time_s(w.settings.frame_rate_hz > 0 ? 1.0 / w.settings.frame_rate_hz : w.settings.exposure_us * 1e-6);
    m.backend("aravis:" + w.info.vendor + "-" + w.info.model + "-" + w.info.serial);
    return m;
  }

  void PublishState() {
    if (!worker_) return;
    ++state_seq_;
    const WorkerStatus w = worker_->status();
    exposure_us_ = w.settings.exposure_us;
    dds_->state->Write(State(w));
  }

  // Health: OK with the counters while connected, ERROR while lost; on a
  // change at once, else every health_period_s.
  void PublishHealth(bool periodic) {
    if (!worker_) return;
    const WorkerStatus w = worker_->status();
    std::ostringstream o;
    if (w.connected) {
      o << "camera " << w.info.id << " " << (w.streaming ? "streaming" : "step mode") << "; frames=" << w.delivered
        << " lost_frames=" << w.lost_frames << " lost_packets=" << w.counters.missing_packets
        << " resent_packets=" << w.counters.resent_packets << " reconnects=" << w.reconnects;
    } else {
      o << "camera " << (options_.camera_id.empty() ? "(first found)" : options_.camera_id) << ": " << w.message
        << "; reconnecting every " << options_.reconnect_period_s << " s";
    }
    const std::string text = o.str();
    if (!periodic && w.connected == was_connected_ && text == last_health_) return;
    if (w.connected) ReportOk(text);
    else ReportError(text);
    was_connected_ = w.connected;
    last_health_ = text;
  }

  std::optional<Pose6> PoseAt(double stamp_s) const {
    std::optional<Pose6> best;
    double best_dt = options_.stage_pose_max_age_s;
    for (const auto& [t, pose] : poses_) {
      const double dt = std::abs(t - stamp_s);
      if (dt <= best_dt) best_dt = dt, best = pose;
    }
    return best;
  }

  void PublishFrame(const BridgeFrame& bf) {
    if (!dds_ || !dds_->frames) return;
    Frame f;
    f.image = bf.raw.image;
    f.seq = bf.seq;
    f.stamp_s = bf.stamp_s;
    f.pixel_size_um = options_.PixelSizeUm();
    f.magnification = options_.magnification;
    f.working_distance_mm = options_.working_distance_mm;
    f.dwell_time_us = exposure_us_;
    f.stage_pose = PoseAt(bf.stamp_s);
    msg::Frame m = dds::ToMsg(f, "camera");
    m.request_id(bf.request_id);
    dds_->frames->Write(m);
    if (dds_->raw) dds_->raw->Write(dds::ToRosImage(m));
  }

  void OnGrab(const msg::GrabRequest& req, msg::ColumnReply* rep) {
    SEMVS_THROW_UNLESS(req.count() >= 1 && req.count() <= options_.max_grab_count,
                       "grab count must be in [1, " << options_.max_grab_count << "], got " << req.count());
    const WorkerStatus w = worker_->status();
    rep->state(State(w));
    if (Status s = worker_->Grab(req.id().request_id(), req.count()); !s.ok()) {
      dds::SetReplyStatus(rep, req.id(), msg::REPLY_ERROR, s.message());
      return;
    }
    pending_[req.id().request_id()] = req;
    dds::SetReplyStatus(rep, req.id(), msg::REPLY_ACCEPTED, std::to_string(req.count()) + " frame(s) queued");
  }

  void FinishGrab(uint64_t id, const Status& s) {
    auto it = pending_.find(id);
    if (it == pending_.end()) return;
    msg::ColumnReply rep;
    rep.state(State(worker_->status()));
    dds::SetReplyStatus(&rep, it->second.id(), s.ok() ? msg::REPLY_OK : msg::REPLY_ERROR, s.ok() ? "done" : s.message());
    dds_->grabs->Reply(it->second, rep);
    pending_.erase(it);
  }

  void OnCommand(const msg::ColumnCommand& req, msg::ColumnReply* rep) {
    rep->state(State(worker_->status()));
    switch (req.kind()) {
      case msg::COLUMN_SET_STREAMING:
        SEMVS_THROW_UNLESS(req.value() == 0 || req.value() == 1, "streaming value must be 0 or 1, got " << req.value());
        worker_->SetStreaming(req.value() == 1);
        break;
      case msg::COLUMN_SET_DWELL_TIME: {
        const msg::ColumnCommand keep = req;
        const Status s = worker_->SetExposure(req.value(), [this, keep](const Status& done) {
          dispatcher().Post([this, keep, done] { FinishExposure(keep, done); });
        });
        SEMVS_THROW_UNLESS(s.ok(), "exposure (dwell time) " << req.value() << " us refused: " << s.message());
        dds::SetReplyStatus(rep, req.id(), msg::REPLY_ACCEPTED, "exposure being set");
        return;
      }
      case msg::COLUMN_SET_AVERAGING:
        SEMVS_THROW_UNLESS(req.value() == 1, "the camera bridge does not average frames (only 1), got " << req.value());
        break;
      default:
        SEMVS_THROW_UNLESS(false, "the camera bridge's magnification and working distance are the lens's "
                                  "(options magnification, working_distance_mm): not settable");
    }
    PublishState();
    rep->state(State(worker_->status()));
  }

  void FinishExposure(const msg::ColumnCommand& req, const Status& s) {
    msg::ColumnReply rep;
    rep.state(State(worker_->status()));
    dds::SetReplyStatus(&rep, req.id(), s.ok() ? msg::REPLY_OK : msg::REPLY_ERROR, s.ok() ? "" : s.message());
    dds_->commands->Reply(req, rep);
    PublishState();
  }

  std::string cli_camera_;
  BridgeOptions options_;
  std::string encoding_;
  std::unique_ptr<AravisOpener> opener_;
  std::unique_ptr<CameraWorker> worker_;
  std::deque<std::pair<double, Pose6>> poses_;  // stage states: (stamp_s, pose)
  std::map<uint64_t, msg::GrabRequest> pending_;
  double exposure_us_ = 0;
  uint64_t state_seq_ = 0;
  bool was_connected_ = true;
  std::string last_health_;

  // Every DDS entity of the adapter, made in OnConfigure, dropped at once (reverse order) in OnShutdown.
  struct DdsEntities {
    std::unique_ptr<dds::Writer<msg::Frame>> frames;
    std::unique_ptr<dds::Writer<sensor_msgs::msg::Image>> raw;
    std::unique_ptr<dds::Writer<msg::ColumnState>> state;
    std::unique_ptr<dds::Reader<msg::StageState>> stage;
    std::unique_ptr<dds::Server<msg::ColumnCommand, msg::ColumnReply>> commands;
    std::unique_ptr<dds::Server<msg::GrabRequest, msg::ColumnReply>> grabs;
  };
  std::unique_ptr<DdsEntities> dds_;
};

}  // namespace
}  // namespace semvs::bridges::camera

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "imaging",
                                 "semvs-bridge-camera (docs/bridges.md): a GenICam/GigE Vision camera through Aravis, serving "
                                 "the imaging topics and reporting health as \"imaging\"",
                                 [] { return std::make_unique<semvs::bridges::camera::CameraBridgeService>(); },
                                 semvs::bridges::camera::BridgeOptionTable().Help());
}
