// semvs-imaging: the imaging service, a thin DDS adapter around the embedded
// SEM simulator (backend "sim") or a recording of real images (backend
// "files": semvs/imaging/recording.h, docs/imaging.md). Everything runs on
// the dispatcher thread.
//
//  - rt/semvs/imaging/grab_request (GrabRequest) → `count` frames on
//    rt/semvs/imaging/frame with request_id = the request's id, each taken
//    at the stage pose current at its scan start; the grab reply is ACCEPTED
//    at once, then OK after the last frame (REFUSED for a bad count).
//  - rt/semvs/imaging/command_request (ColumnCommand) → validated column
//    change; reply OK with the new state, or REFUSED with the reason and the
//    unchanged state.
//  - rt/semvs/imaging/state (ColumnState, transient local): on every change.
//  - follows rt/semvs/stage/state (device `device_id`) as the sample pose.
//  - streaming: frames with request_id 0 at the scan rate (`pacing:
//    realtime`) or as fast as `stream_max_hz` allows (`pacing: fast`).
#include <algorithm>
#include <chrono>
#include <deque>
#include <memory>
#include <optional>

#include "imaging_msg.h"
#include "imaging_options.h"
#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/frame_transport.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/dds/writer_binding.h"
#include "semvs/imaging/column_control.h"
#include "semvs/imaging/recording.h"
#include "semvs/imaging/sim.h"

namespace semvs::imaging {
namespace {

using SteadyClock = std::chrono::steady_clock;

double WallS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

enum class Pacing { kFast, kRealtime };

class ImagingService : public dds::ManagedService {
 public:
  ImagingService() : ManagedService("imaging") {}

  void AddCliOptions(CLI::App& app) override {
    app.add_option("--scenario", cli_scenario_, "scenario name or .yaml path (overrides the config)");
    app.add_option("--backend", cli_backend_, "sim | files (overrides the config)");
    app.add_option("--files", cli_files_dir_, "backend files: the recording's directory (files.dir)");
  }

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    // an InputError becomes InvalidInput in ManagedService::Configure
    options_ = ServiceOptionTable().Read(config);
    if (!cli_scenario_.empty()) options_.scenario = cli_scenario_;
    if (!cli_backend_.empty()) options_.backend = cli_backend_;
    if (!cli_files_dir_.empty()) options_.files.dir = cli_files_dir_;
    std::string why;
    if (!ServiceOptionTable().Validate(options_, &why)) return InvalidInput("imaging config: " + why);
    scenario_ = sim::LoadScenario(options_.scenario);
    scope_ = std::make_unique<sim::Microscope>(scenario_);
    column_ = scenario_.column;
    if (options_.backend == "files") {
      Result<Recording> r = Recording::Load(options_.files);
      if (!r.ok()) return r.status();
      recording_ = std::make_unique<Recording>(*r);
      column_ = RecordedColumn(column_, *recording_);
    }
    focus_ = sim::StepLensHysteresis(column_.working_distance_mm, scenario_.physics.lens_hysteresis_um, {});
    pose_ = options_.initial_pose == "goal"
                ? scenario_.goal_pose
                : Pose6::FromVector(scenario_.goal_pose.AsVector() + scenario_.start_offset.AsVector());
    streaming_ = options_.streaming;
    pacing_ = options_.pacing == "realtime" ? Pacing::kRealtime : Pacing::kFast;
    seed_ = options_.seed != 0 ? options_.seed : scenario_.seed;
    t0_ = SteadyClock::now();

    dds_ = std::make_unique<DdsEntities>();
    dds_->frames = participant().MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    if (frame_transport() != dds::FrameTransport::kCopy)
      dds_->zero_copy = std::make_unique<dds::ZeroCopyFrameWriter>(participant().options().domain_id, "semvs-imaging");
    if (options_.publish_image_raw)
      dds_->raw = participant().MakeWriter<sensor_msgs::msg::Image>(dds::topics::kImagingImageRaw, dds::qos::kImageStream);
    dds_->state = participant().MakeWriter<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
    if (options_.follow_stage) {
      // States only from the stage's process (writer_binding.h); lenient
      // until the stage's health is seen (a test peer without health).
      dds_->health = std::make_unique<dds::HealthMonitor>(participant());
      dds_->stage_from = std::make_unique<dds::WriterBinding>(*dds_->health, "stage", "stage states", false);
      dds_->stage = participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
      dispatcher().On<msg::StageState>(*dds_->stage, [this](const msg::StageState& s, const dds::SampleInfo& info) {
        if (s.device_id() != options_.device_id || !dds_->stage_from->Accept(info)) return;
        pose_ = dds::FromMsg(s.pose());
        stage_seen_ = true;
      });
    }
    dds_->commands = std::make_unique<dds::Server<msg::ColumnCommand, msg::ColumnReply>>(
        participant(), dispatcher(), dds::topics::kImagingCommand,
        [this](const msg::ColumnCommand& req, msg::ColumnReply* rep) { OnCommand(req, rep); });
    dds_->grabs = std::make_unique<dds::Server<msg::GrabRequest, msg::ColumnReply>>(
        participant(), dispatcher(), dds::topics::kImagingGrab,
        [this](const msg::GrabRequest& req, msg::ColumnReply* rep) { OnGrab(req, rep); });
    dispatcher().Every(std::chrono::milliseconds(2), [this] { Tick(); }, "scan");
    PublishState();
    if (recording_)
      spdlog::info("imaging: backend files, {} frames {}x{} from {} ({}), {} pacing, {}", recording_->size(),
                   recording_->width(), recording_->height(), options_.files.dir, options_.files.order, options_.pacing,
                   streaming_ ? "streaming" : "step mode");
    else
      spdlog::info("imaging: backend sim, scenario {} ({}), {} pacing, {}", scenario_.name, scenario_.description,
                   options_.pacing, streaming_ ? "streaming" : "step mode");
    return Status::Ok();
  }

  void OnDeactivate() override {
    streaming_ = false;
    scan_.reset();
    grabs_pending_.clear();
  }

  void OnShutdown() override {
    dds_.reset();
  }

 private:
  // A frame being scanned: rendered at scan start, published when due.
  struct Scan {
    uint64_t request_id = 0;  // 0: streamed
    SteadyClock::time_point due;
    sim::SimImage image;
  };
  struct PendingGrab {
    msg::GrabRequest request;
    uint32_t remaining = 0;
  };

  double SimTimeS() const { return std::chrono::duration<double>(SteadyClock::now() - t0_).count(); }

  double PixelSizeUm() const {
    return recording_ ? recording_->options().pixel_size_um : 1.0 / scope_->PixelsPerUm(column_);
  }

  // The column of a recording: its size, the first frame's magnification and WD.
  static sim::ColumnState RecordedColumn(sim::ColumnState c, const Recording& r) {
    const Frame first = r.ToFrame(0);
    c.width = r.width();
    c.height = r.height();
    c.magnification = first.magnification;
    c.working_distance_mm = first.working_distance_mm;
    return c;
  }

  void PublishState() {
    dds_->state->Write(ToMsg(column_, PixelSizeUm(), streaming_, options_.backend, ++state_seq_));
  }

  void OnCommand(const msg::ColumnCommand& req, msg::ColumnReply* rep) {
    // The reply always carries the state after the command (unchanged if refused).
    rep->state(ToMsg(column_, PixelSizeUm(), streaming_, options_.backend, state_seq_));
    if (req.kind() == msg::COLUMN_SET_STREAMING) {
      SEMVS_THROW_UNLESS(req.value() == 0 || req.value() == 1, "streaming value must be 0 or 1, got " << req.value());
      streaming_ = req.value() == 1;
      next_stream_ = SteadyClock::now();
    } else {
      SEMVS_THROW_UNLESS(!recording_ || req.kind() == msg::COLUMN_SET_WORKING_DISTANCE,
                         "backend files: only the working distance (which picks the nearest recorded frame with "
                         "files.order nearest_wd) and streaming can be set; the rest is the recording's");
      const Result<sim::ColumnSetting> setting = SettingOf(req.kind());
      SEMVS_THROW_UNLESS(setting.ok(), setting.status().message());
      const Result<sim::ColumnState> next = sim::ApplyColumnSetting(column_, *setting, req.value());
      if (!next.ok()) {
        dds::SetReplyStatus(rep, req.id(), msg::REPLY_REFUSED, next.status().message());
        spdlog::info("imaging: refused command from {}: {}", req.id().requester(), next.status().message());
        return;
      }
      column_ = *next;
      if (*setting == sim::ColumnSetting::kWorkingDistance)
        focus_ = sim::StepLensHysteresis(column_.working_distance_mm, scenario_.physics.lens_hysteresis_um, focus_);
    }
    PublishState();
    rep->state(ToMsg(column_, PixelSizeUm(), streaming_, options_.backend, state_seq_));
  }

  void OnGrab(const msg::GrabRequest& req, msg::ColumnReply* rep) {
    SEMVS_THROW_UNLESS(req.count() >= 1 && req.count() <= options_.max_grab_count,
                       "grab count must be in [1, " << options_.max_grab_count << "], got " << req.count());
    grabs_pending_.push_back(PendingGrab{req, req.count()});
    rep->state(ToMsg(column_, PixelSizeUm(), streaming_, options_.backend, state_seq_));
    dds::SetReplyStatus(rep, req.id(), msg::REPLY_ACCEPTED, std::to_string(req.count()) + " frame(s) queued");
    dispatcher().Post([this] { Tick(); });
  }

  // Starts a scan: renders the frame at the current stage pose; due after
  // the frame time (realtime) or at once (fast).
  void StartScan(uint64_t request_id) {
    if (recording_) return StartReplay(request_id);
    sim::ColumnState col = column_;
    col.working_distance_mm = focus_.effective_wd_mm;  // what the lens really does
    Scan s;
    s.request_id = request_id;
    const double t = SimTimeS();
    s.image = scope_->Render(pose_, col, seed_ + (++frame_seq_), t);
    s.image.frame.working_distance_mm = column_.working_distance_mm;  // the commanded value
    s.image.frame.seq = frame_seq_;
    s.due = SteadyClock::now();
    if (pacing_ == Pacing::kRealtime)
      s.due += std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(col.FrameTimeS()));
    scan_ = std::move(s);
  }

  // Backend files: the recorded frame for the current pose / WD, due at once
  // (fast) or after the column's frame time (realtime).
  void StartReplay(uint64_t request_id) {
    const Result<size_t> pick = recording_->Pick(pose_, column_.working_distance_mm);
    if (!pick.ok()) {
      FailGrabs(pick.status().message());
      streaming_ = false;
      ReportError(pick.status().message());
      return;
    }
    Scan s;
    s.request_id = request_id;
    s.image.frame = recording_->ToFrame(*pick);
    if (!s.image.frame.stage_pose && stage_seen_) s.image.frame.stage_pose = pose_;  // unrecorded: the live stage's
    s.image.frame.seq = ++frame_seq_;
    s.due = SteadyClock::now();
    if (pacing_ == Pacing::kRealtime)
      s.due += std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(column_.FrameTimeS()));
    scan_ = std::move(s);
  }

  void FailGrabs(const std::string& why) {
    for (const PendingGrab& g : grabs_pending_) {
      msg::ColumnReply rep;
      rep.state(ToMsg(column_, PixelSizeUm(), streaming_, options_.backend, state_seq_));
      dds::SetReplyStatus(&rep, g.request.id(), msg::REPLY_ERROR, why);
      dds_->grabs->Reply(g.request, rep);
    }
    grabs_pending_.clear();
  }

  // Zero-copy (frame_transport.h) for readers on this host, the copying
  // topic for the others, serialised only when a reader is matched to it.
  void Publish(Scan& s) {
    s.image.frame.stamp_s = WallS();
    if (dds_->zero_copy && !dds_->zero_copy->Write(s.image.frame, s.request_id)) {
      // Too large for the plain classes (or refused): back to the copying
      // topic alone; readers notice the zero-copy writer is gone.
      spdlog::warn("imaging: zero-copy write of a {}x{} frame refused; copying topic only from now", s.image.frame.image.cols,
                   s.image.frame.image.rows);
      dds_->zero_copy.reset();
    }
    if (dds_->zero_copy && dds_->frames->matched() == 0 && !dds_->raw) return;
    msg::Frame m = dds::ToMsg(s.image.frame);
    m.request_id(s.request_id);
    dds_->frames->Write(m);
    if (dds_->raw) dds_->raw->Write(dds::ToRosImage(m));
  }

  // At most one scan finished and one started per call, then back to the
  // dispatcher: commands and grabs are served between frames even when a
  // frame takes longer to render than 1 / stream_max_hz.
  void Tick() {
    const auto now = SteadyClock::now();
    if (scan_ && now >= scan_->due) FinishScan();
    if (scan_) return;  // one beam: one scan at a time
    if (!grabs_pending_.empty()) {
      StartScan(grabs_pending_.front().request.id().request_id());
    } else if (streaming_ && now >= next_stream_) {
      if (pacing_ == Pacing::kFast)
        next_stream_ = now + std::chrono::duration_cast<SteadyClock::duration>(
                                 std::chrono::duration<double>(1.0 / options_.stream_max_hz));
      StartScan(0);
    }
    if (scan_ && scan_->due <= SteadyClock::now()) FinishScan();  // fast pacing: publish at once
  }

  // Publishes the current scan and answers its grab once all its frames are out.
  void FinishScan() {
    Scan done = std::move(*scan_);
    scan_.reset();
    Publish(done);
    if (done.request_id == 0 || grabs_pending_.empty() ||
        grabs_pending_.front().request.id().request_id() != done.request_id)
      return;
    PendingGrab& g = grabs_pending_.front();
    if (--g.remaining > 0) return;
    msg::ColumnReply rep;
    rep.state(ToMsg(column_, PixelSizeUm(), streaming_, options_.backend, state_seq_));
    dds::SetReplyStatus(&rep, g.request.id(), msg::REPLY_OK, "done");
    dds_->grabs->Reply(g.request, rep);
    grabs_pending_.pop_front();
  }

  std::string cli_scenario_, cli_backend_, cli_files_dir_;
  ServiceOptions options_;
  std::unique_ptr<Recording> recording_;  // backend files
  sim::Scenario scenario_;
  std::unique_ptr<sim::Microscope> scope_;
  sim::ColumnState column_;
  sim::LensHysteresisState focus_;
  Pose6 pose_;
  bool stage_seen_ = false;
  bool streaming_ = false;
  Pacing pacing_ = Pacing::kFast;
  uint64_t seed_ = 1;
  uint64_t frame_seq_ = 0, state_seq_ = 0;
  SteadyClock::time_point t0_, next_stream_;
  std::optional<Scan> scan_;
  std::deque<PendingGrab> grabs_pending_;

  // Every DDS entity of the adapter, made in OnConfigure, dropped at once (reverse order) in OnShutdown.
  struct DdsEntities {
    std::unique_ptr<dds::HealthMonitor> health;
    std::unique_ptr<dds::WriterBinding> stage_from;
    std::unique_ptr<dds::Writer<msg::Frame>> frames;
    std::unique_ptr<dds::ZeroCopyFrameWriter> zero_copy;
    std::unique_ptr<dds::Writer<sensor_msgs::msg::Image>> raw;
    std::unique_ptr<dds::Writer<msg::ColumnState>> state;
    std::unique_ptr<dds::Reader<msg::StageState>> stage;
    std::unique_ptr<dds::Server<msg::ColumnCommand, msg::ColumnReply>> commands;
    std::unique_ptr<dds::Server<msg::GrabRequest, msg::ColumnReply>> grabs;
  };
  std::unique_ptr<DdsEntities> dds_;
};

}  // namespace
}  // namespace semvs::imaging

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "imaging", "SEM imaging service (embedded simulator, or recorded images with --backend files)",
                                 [] { return std::make_unique<semvs::imaging::ImagingService>(); },
                                 semvs::imaging::ServiceOptionTable().Help());
}
