// semvs-supervisor: composes the services into the hybrid 6-DoF positioning
// of thesis ch. 5. The loop is semvs::supervisor::RunPosition (the core,
// position_loop.h); this adapter serves the requests and gives the loop its
// port over DDS (DdsPositionIo, position_io_dds.cpp).
//
// Serves rt/semvs/supervisor/request (SupervisorRequest → SupervisorReply):
//  - SUP_AUTOFOCUS, SUP_TEACH, SUP_POSITION, SUP_CALIBRATE: answered
//    REPLY_ACCEPTED at once (or REFUSED: busy, a required service missing),
//    then a final reply; AUTOFOCUS and CALIBRATE are forwarded to
//    semvs-autofocus and semvs-calibration;
//  - SUP_ABORT: stops the run in progress (stage stopped), reply OK.
// Publishes SupervisorStatus on rt/semvs/supervisor/status every iteration.
// Step and continuous mode, the coarse switch, the stop on every exit: see
// position_loop.h.
// A required service that disappears mid-run stops the stage; the reply names
// it and the time to halt. Every POSITION run writes a report (report/).
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include "report/report.h"
#include "report/retention.h"
#include "position_io_dds.h"
#include "supervisor_options.h"
#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/supervisor/hybrid.h"

namespace semvs::supervisor {
namespace {

using namespace std::chrono_literals;
namespace topics = dds::topics;

class SupervisorService : public dds::ManagedService {
 public:
  SupervisorService() : ManagedService("supervisor") {}

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    o_ = ReadOptions(config);
    auto& p = participant();
    health_ = std::make_unique<dds::HealthMonitor>(p);
    autofocus_ = std::make_unique<dds::Client<msg::AutofocusRequest, msg::AutofocusReply>>(p, topics::kAutofocusRequest);
    calibration_ =
        std::make_unique<dds::Client<msg::CalibrationRequest, msg::CalibrationReply>>(p, topics::kCalibrationRequest);
    dfd_ = std::make_unique<dds::Client<msg::DfdRequest, msg::DfdReply>>(p, topics::kDfdRequest);
    imaging_command_ = std::make_unique<dds::Client<msg::ColumnCommand, msg::ColumnReply>>(p, topics::kImagingCommand);
    depth_map_ = p.MakeReader<msg::DepthMap>(topics::kDfdDepthMap, dds::qos::kState);
    column_state_ = p.MakeReader<msg::ColumnState>(topics::kImagingState, dds::qos::kState);
    // Every blocking call of a run ends within ~0.1 s of a required service's
    // loss (its health liveliness, 1 s lease) or an abort, instead of waiting
    // out its timeout; not while the stage is being stopped (best effort).
    io_ = std::make_unique<DdsPositionIo>(p, o_, [this] { Check(); });
    const auto check = [this] { Check(); };
    autofocus_->SetWaitCheck(check);
    calibration_->SetWaitCheck(check);
    dfd_->SetWaitCheck(check);
    server_ = std::make_unique<dds::Server<msg::SupervisorRequest, msg::SupervisorReply>>(
        p, dispatcher(), topics::kSupervisorRequest,
        [this](const msg::SupervisorRequest& req, msg::SupervisorReply* rep) { OnRequest(req, rep); });
    return Status::Ok();
  }

  void OnDeactivate() override {
    abort_ = true;
    if (worker_.joinable()) worker_.join();
  }
  void OnShutdown() override {
    server_.reset();
    io_.reset();
    column_state_.reset();
    depth_map_.reset();
    imaging_command_.reset();
    dfd_.reset();
    autofocus_.reset();
    calibration_.reset();
    health_.reset();
  }

 private:
  void OnRequest(const msg::SupervisorRequest& req, msg::SupervisorReply* rep) {
    if (req.kind() == msg::SUP_ABORT) {
      SEMVS_THROW_UNLESS(busy_, "nothing to abort: no run in progress");
      abort_ = true;
      rep->status().message("abort requested");
      return;
    }
    SEMVS_THROW_UNLESS(!busy_, "busy: a run is in progress (abort it first)");
    if (req.kind() == msg::SUP_POSITION && !req.mode().empty()) {
      Mode m;
      SEMVS_THROW_UNLESS(ParseMode(req.mode(), &m), "mode must be step, continuous or empty, not '" << req.mode() << "'");
    }
    SEMVS_THROW_UNLESS(req.kind() != msg::SUP_POSITION || req.law().empty() || req.law() == "hybrid" ||
                           req.law() == "pose",
                       "law must be hybrid, pose or empty, not '" << req.law() << "'");
    if (worker_.joinable()) worker_.join();
    // Bring-up check, in the declared order. A service that just started may
    // not have been discovered yet: allow it a short discovery window.
    std::vector<std::string> need = o_.required;
    if (req.kind() == msg::SUP_AUTOFOCUS) need.push_back("autofocus");
    if (req.kind() == msg::SUP_CALIBRATE) need.push_back("calibration");
    if (req.kind() == msg::SUP_POSITION && req.law() == "pose") need.push_back("tracker");
    if (req.kind() == msg::SUP_TEACH && o_.teach_depth_map == "on") {
      SEMVS_THROW_UNLESS(health_->WaitHealthy("dfd", 15s),
                         "teach_depth_map is on but the dfd service is not running (it measures the height map)");
      need.push_back("dfd");
    }
    for (const auto& s : need)
      SEMVS_THROW_UNLESS(health_->WaitHealthy(s, 15s), "required service '" << s << "' is not running or not healthy");
    if (req.kind() == msg::SUP_POSITION) SEMVS_THROW_UNLESS(taught_, "no goal taught: send SUP_TEACH first");
    watched_ = need;  // the worker is joined: no run reads it now
    busy_ = true;
    abort_ = false;
    rep->status().code(msg::REPLY_ACCEPTED);
    worker_ = std::thread([this, req] {
      msg::SupervisorReply final = Execute(req);
      busy_ = false;
      dispatcher().Post([this, req, final] { server_->Reply(req, final); });
    });
  }

  msg::SupervisorReply Execute(const msg::SupervisorRequest& req) {
    msg::SupervisorReply rep;
    const auto t0 = dds::Clock::now();
    try {
      switch (req.kind()) {
        case msg::SUP_AUTOFOCUS: RunAutofocus(&rep); break;
        case msg::SUP_TEACH: RunTeach(&rep); break;
        case msg::SUP_POSITION: RunPosition(req, &rep); break;
        case msg::SUP_CALIBRATE: RunCalibrate(&rep); break;
        default: break;
      }
    } catch (const RunStopped& e) {
      // The loop stopped the stage already; its message says how.
      rep.status().code(e.status.code() == StatusCode::kCancelled ? msg::REPLY_CANCELLED : msg::REPLY_ERROR);
      rep.status().message(e.status.code() == StatusCode::kCancelled ? e.status.message()
                                                                      : "fault: " + e.status.message());
      if (e.status.code() != StatusCode::kCancelled) PublishStatus("fault", 0, {}, 0, {}, rep.status().message());
    } catch (const RunAborted& e) {
      const double halt_ms = StopStage(e.what());
      rep.status().code(msg::REPLY_CANCELLED);
      rep.status().message(std::string(e.what()) + "; " + HaltText(halt_ms));
    } catch (const std::exception& e) {
      const double halt_ms = StopStage(e.what());
      rep.status().code(msg::REPLY_ERROR);
      rep.status().message(std::string("fault: ") + e.what() + "; " + HaltText(halt_ms));
      PublishStatus("fault", 0, {}, 0, {}, rep.status().message());
    }
    rep.wall_s(std::chrono::duration<double>(dds::Clock::now() - t0).count());
    spdlog::info("{}", rep.status().message());
    return rep;
  }

  // Fails the run if a service it needs is gone or an abort was asked for.
  void Check() {
    if (abort_) throw RunAborted("aborted by request");
    for (const auto& s : watched_)
      if (!health_->IsHealthy(s)) throw std::runtime_error("required service '" + s + "' disappeared");
  }

  // Stops the stage (io_->StopStageMs) and says how long it took.
  double StopStage(const std::string& reason) { return io_->StopStageMs(reason); }

  static std::string HaltText(double halt_ms) { return supervisor::HaltText(StopReport{halt_ms, std::nullopt}); }

  void PublishStatus(const std::string& phase, uint32_t it, const Pose6& err, double enorm,
                     const IterationRecord& rec, const std::string& message) {
    io_->PublishStatus(phase, it, err, enorm, rec, message);
  }

  void RunAutofocus(msg::SupervisorReply* rep) {
    PublishStatus("autofocus", 0, {}, 0, {}, "autofocus (" + o_.autofocus_method + ")");
    msg::AutofocusRequest req;
    req.method(o_.autofocus_method);
    uint64_t id = 0;
    auto r = autofocus_->Call(req, 10s, &id);
    if (!r.ok()) throw std::runtime_error("autofocus: " + r.status().ToString());
    while (r->status().code() == msg::REPLY_ACCEPTED) {
      Check();
      r = autofocus_->WaitReply(id, 120s);
      if (!r.ok()) throw std::runtime_error("autofocus: " + r.status().ToString());
    }
    rep->status().message("autofocus: WD " + std::to_string(r->working_distance_mm()) + " mm in " +
                          std::to_string(r->images()) + " images, confidence " + std::to_string(r->confidence()) +
                          (r->status().message().empty() ? "" : " (" + r->status().message() + ")"));
  }

  // SUP_TEACH: the desired image at the current pose (the goal), its G*, the
  // G-peak offset and — teach_depth_map — the goal view's height map measured
  // by dfd, on which the servo builds the desired image.
  void RunTeach(msg::SupervisorReply* rep) {
    PublishStatus("teach", 0, {}, 0, {}, "recording the desired image");
    taught_ = false;
    // The servo still has no (or an old) desired image: its output is not used here.
    AcquiredMsg a = io_->AcquireMsg(std::nullopt, /*with_servo=*/false);
    if (a.dfd.status() != msg::REPLY_OK && a.dfd.status() != msg::REPLY_ACCEPTED)
      throw std::runtime_error("no gradient on the desired image: " + a.dfd.message());
    std::string servo_said = SetDesired(a.frame);
    std::string map_note;
    if (WantDepthMap(servo_said, &map_note)) {
      const msg::DepthMap map = MeasureDepthMap(a.frame, rep);
      servo_said = SetDesiredOnMap(a.frame, map);
      map_note = "; height map measured (" + std::to_string(map.frames()) + " frames, coverage " +
                 std::to_string(map.coverage()) + ")";
    }
    FillPriors(servo_said, rep);
    desired_ = a.frame;
    io_->set_desired(a.frame);
    g_desired_ = a.dfd.gradient_g();
    goal_truth_ = a.frame.stage_pose_known() ? std::optional<Pose6>(dds::FromMsg(a.frame.stage_pose())) : std::nullopt;
    g_peak_offset_um_ = 0;
    std::string peak_note;
    if (o_.teach_g_peak) {
      auto off = MeasureGPeak(*io_, DepthOfFieldUm(a.frame));
      if (!off.ok()) throw RunStopped{off.status()};  // an abort, a lost service, a refused move
      if (off->measured) {
        g_peak_offset_um_ = off->offset_um;
        peak_note = "; G peaks " + std::to_string(off->offset_um) + " um from the goal";
      } else {
        peak_note = "; G peak not measured (" + off->why + "): z aims at the peak";
      }
    }
    taught_ = true;
    teach_reply_ = *rep;
    rep->status().message("taught: frame " + std::to_string(a.frame.header().seq()) + ", G* = " +
                          std::to_string(g_desired_) + peak_note + map_note + "; servo depth: " +
                          rep->height_map_source());
  }

  // SERVO_SET_DESIRED with `f`; returns the servo's reply message (it names
  // the depth and the camera-to-stage transform it used).
  std::string SetDesired(const msg::Frame& f) {
    msg::ServoRequest sr;
    sr.kind(msg::SERVO_SET_DESIRED);
    sr.use_frame(true);
    sr.desired(f);
    auto r = io_->servo().Call(sr, 20s);
    if (!r.ok()) throw std::runtime_error("servo refused the desired image: " + r.status().message());
    return r->status().message();
  }

  // Whether this teach measures a height map (teach_depth_map); `note` says
  // why not when it does not. A servo that takes maps from the topic says so
  // in its SET_DESIRED reply.
  bool WantDepthMap(const std::string& servo_said, std::string* note) {
    if (o_.teach_depth_map == "off") return false;
    const bool takes_topic = servo_said.find(topics::kDfdDepthMap) != std::string::npos;
    if (o_.teach_depth_map == "on") {
      if (!health_->IsHealthy("dfd"))
        throw std::runtime_error("teach_depth_map is on but the dfd service is not running (it measures the map)");
      if (!takes_topic)
        throw std::runtime_error(std::string("teach_depth_map is on but the servo does not take maps from ") +
                                 topics::kDfdDepthMap + " (start it with --set height_map_source=topic); it said: " +
                                 servo_said);
      return true;
    }
    if (!takes_topic) return false;  // the servo has its own depth (a file, or none)
    if (!health_->IsHealthy("dfd")) {
      *note = "; no height map measured: the dfd service is not running";
      return false;
    }
    return true;
  }

  // DFD_DEPTH_MAP at the current pose: a focus sweep of 41 frames over ±1.6
  // depths of field through the stage (dfd returns it to the start), imaging
  // streaming for its duration. Returns the published map of this sweep.
  msg::DepthMap MeasureDepthMap(const msg::Frame& goal, msg::SupervisorReply* rep) {
    const auto t0 = dds::Clock::now();
    const double half_um = 1.6 * DepthOfFieldUm(goal);
    msg::DfdRequest r;
    r.kind(msg::DFD_DEPTH_MAP);
    r.z_from_um(-half_um);
    r.z_to_um(half_um);
    r.z_step_um(2 * half_um / 40);
    PublishStatus("teach", 0, {}, 0, {}, "measuring the height map: focus sweep of 41 frames over +-" +
                                             std::to_string(half_um) + " um");
    const bool was_streaming = StreamingNow();
    if (!was_streaming) SetStreaming(true);
    Result<msg::DfdReply> done = Status(StatusCode::kFailed, "");
    try {
      done = CallDfd(r);
    } catch (...) {
      if (!was_streaming) SetStreaming(false);
      throw;
    }
    if (!was_streaming) SetStreaming(false);
    if (!done.ok()) throw std::runtime_error("depth map: " + done.status().ToString());
    if (done->status().code() != msg::REPLY_OK)
      throw std::runtime_error("depth map: dfd: " + done->status().message());
    msg::DepthMap map;
    dds::SampleInfo info;
    bool got = false;
    const auto deadline = dds::Clock::now() + 10s;
    while (!got && dds::Clock::now() < deadline) {
      Check();
      if (depth_map_->WaitTake(&map, 100ms, &info)) got = info.valid_data && map.frame_seq() > goal.header().seq();
    }
    if (!got) throw std::runtime_error("depth map: dfd replied OK but no new map on rt/semvs/dfd/depth_map");
    rep->height_map_measured(true);
    rep->height_map_coverage(map.coverage());
    rep->height_map_frames(map.frames());
    rep->height_map_sweep_s(std::chrono::duration<double>(dds::Clock::now() - t0).count());
    return map;
  }

  // Sends `r` to dfd and waits its final reply (Check() between waits).
  Result<msg::DfdReply> CallDfd(const msg::DfdRequest& r) {
    uint64_t id = 0;
    Result<msg::DfdReply> done = dfd_->Call(r, 20s, &id);
    const auto deadline = dds::Clock::now() + 600s;
    while (done.ok() && done->status().code() == msg::REPLY_ACCEPTED) {
      do {
        Check();
        if (dds::Clock::now() > deadline) return Timeout("no depth map within 600 s");
        done = dfd_->WaitReply(id, 1000ms);
      } while (!done.ok() && done.status().code() == StatusCode::kTimeout);
    }
    return done;
  }

  // Imaging's stream mode on/off (the dfd sweep takes the frames scanned at each z).
  void SetStreaming(bool on) {
    msg::ColumnCommand c;
    c.kind(msg::COLUMN_SET_STREAMING);
    c.value(on ? 1 : 0);
    auto r = imaging_command_->Call(c, 10s);
    if (!r.ok()) throw std::runtime_error(std::string("imaging: streaming ") + (on ? "on" : "off") + ": " +
                                          r.status().ToString());
    if (r->status().code() != msg::REPLY_OK)
      throw std::runtime_error(std::string("imaging refused streaming ") + (on ? "on" : "off") + ": " +
                               r->status().message());
    column_ = r->state();
  }

  // Whether imaging streams (its latest column state; false when none was seen).
  bool StreamingNow() {
    ImagingModel();  // refreshes column_
    return column_ && column_->streaming();
  }

  // SET_DESIRED again until the servo names `map` (it reaches the servo
  // asynchronously); the servo's reply message.
  std::string SetDesiredOnMap(const msg::Frame& f, const msg::DepthMap& map) {
    const std::string want = std::string(topics::kDfdDepthMap) + " (frame " + std::to_string(map.frame_seq()) + ",";
    const auto deadline = dds::Clock::now() + 20s;
    std::string said;
    do {
      Check();
      said = SetDesired(f);
      if (said.find(want) != std::string::npos) return said;
    } while (dds::Clock::now() < deadline);
    throw std::runtime_error("the servo did not take the measured depth map within 20 s; it said: " + said);
  }

  // The reply's prior sources from the servo's SET_DESIRED message
  // ("...; depth: <source>, camera_T_stage <source>").
  static void FillPriors(const std::string& servo_said, msg::SupervisorReply* rep) {
    const std::string depth_key = "; depth: ", cts_key = ", camera_T_stage ";
    const size_t d = servo_said.find(depth_key), c = servo_said.rfind(cts_key);
    if (d != std::string::npos && c != std::string::npos && c > d) {
      rep->height_map_source(servo_said.substr(d + depth_key.size(), c - d - depth_key.size()));
      rep->camera_t_stage_source(servo_said.substr(c + cts_key.size()));
    } else {
      rep->height_map_source("unknown (servo: " + servo_said + ")");
      rep->camera_t_stage_source("unknown");
    }
  }

  // Eq. 1.2 with this frame's pixel size and working distance.
  double DepthOfFieldUm(const msg::Frame& f) const {
    return 2 * f.pixel_size_um() / (o_.aperture_radius_um / (f.working_distance_mm() * 1000));
  }

  // The projection model of the running imaging scenario (its column state),
  // "" when imaging has published none (the calibration service's default).
  std::string ImagingModel() {
    msg::ColumnState st;
    dds::SampleInfo info;
    if (!column_) {
      if (column_state_->WaitTake(&st, 2000ms)) column_ = st;
    }
    while (column_state_->TakeNext(&st, &info))
      if (info.valid_data) column_ = st;
    if (!column_) return "";
    return column_->projection() == msg::PROJECTION_PERSPECTIVE ? "perspective" : "parallel";
  }

  // Forwards to semvs-calibration: it drives the stage through its rig pose
  // set (docs/calibration.md) and grabs from imaging. The model is the
  // running scenario's; the chessboard field is chosen by the calibration
  // service from its rig and the frames' pixel size. The stage is brought
  // back to where it was, so a taught goal and a following POSITION hold.
  void RunCalibrate(msg::SupervisorReply* rep) {
    const std::string model = ImagingModel();
    PublishStatus("calibrate", 0, {}, 0, {}, "calibrating (" + (model.empty() ? "default" : model) + " model)");
    const Pose6 start = io_->CurrentStagePose();
    msg::CalibrationRequest cr;
    cr.model(model);
    uint64_t id = 0;
    Result<msg::CalibrationReply> r = calibration_->Call(cr, 20s, &id);
    const auto deadline = dds::Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(o_.calibration_timeout_s * 1000));
    while (r.ok() && r->status().code() == msg::REPLY_ACCEPTED) {
      do {
        Check();
        if (dds::Clock::now() > deadline)
          throw std::runtime_error("calibration: no result within " + std::to_string(o_.calibration_timeout_s) + " s");
        r = calibration_->WaitReply(id, 1000ms);
      } while (!r.ok() && r.status().code() == StatusCode::kTimeout);
    }
    const Pose6 back = io_->Move(msg::STAGE_MOVE_ABSOLUTE, start);
    if (!r.ok()) throw std::runtime_error("calibration: " + r.status().ToString() + " (stage back at the start pose)");
    const msg::CalibrationResult& c = r->result();
    const bool parallel = c.model() == "parallel";
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "calibrated (%s model): p = %.6g x %.6g %s, rms %.3f px over %zu views, M %.6g; stage back at "
                  "the start pose (%s)",
                  c.model().c_str(), c.px(), c.py(), parallel ? "px/um" : "px (focal)", c.rms_px(),
                  c.view_rms_px().size(), c.magnification(), back.ToStringDegrees().c_str());
    rep->status().message(buf);
  }

  // The loop's options for this request (mode, law, coarse, limits).
  PositionOptions LoopOptions(const msg::SupervisorRequest& req) const {
    PositionOptions po;
    po.mode = o_.mode;
    if (!req.mode().empty()) ParseMode(req.mode(), &po.mode);  // checked when the request came in
    if (!req.law().empty()) ParseLaw(req.law(), &po.law);
    po.coarse = req.coarse();
    if (req.move_to_start()) po.start_offset = dds::FromMsg(req.start_offset());
    po.hybrid = o_.hybrid;
    if (req.max_iterations() > 0) po.hybrid.max_iterations = static_cast<int>(req.max_iterations());
    po.latency_compensation = o_.latency_compensation;
    po.velocity_timeout_periods = o_.velocity_timeout_periods;
    po.max_rates << o_.max_speed_um_s, o_.max_speed_um_s, o_.max_speed_um_s, o_.max_rate_deg_s * kDegToRad,
        o_.max_rate_deg_s * kDegToRad, o_.max_rate_deg_s * kDegToRad;
    po.pose_gain = o_.pose_gain;
    return po;
  }

  std::string ReportConfig(const PositionOptions& po, const HybridOptions& ho) const {
    YAML::Emitter e;
    e << YAML::BeginMap << YAML::Key << "scenario" << YAML::Value << o_.scenario << YAML::Key << "mode"
      << YAML::Value << ToString(po.mode) << YAML::Key << "law" << YAML::Value << ToString(po.law) << YAML::Key
      << "coarse" << YAML::Value << po.coarse << YAML::Key << "loop" << YAML::Value << RunSummary::kLoop
      << YAML::Key << "max_iterations" << YAML::Value << ho.max_iterations << YAML::Key << "lambda" << YAML::Value
      << ho.lambda << YAML::Key << "lambda_z" << YAML::Value << ho.lambda_z << YAML::Key << "depth_of_field_um"
      << YAML::Value << ho.depth_of_field_um << YAML::Key << "z_refine_frames" << YAML::Value << ho.z_refine_frames
      << YAML::Key << "probe_step_um" << YAML::Value << ho.ProbeStepUm() << YAML::Key << "max_z_step_um"
      << YAML::Value << ho.MaxZStepUm() << YAML::Key << "coupling" << YAML::Value << ho.coupling << YAML::EndMap;
    return e.c_str();
  }

  // The priors of the taught goal, for the report.
  std::vector<std::pair<std::string, std::string>> ReportPriors() const {
    const msg::SupervisorReply& t = teach_reply_;
    std::string map = t.height_map_source();
    if (t.height_map_measured())
      map = "measured at teach (dfd focus sweep, " + std::to_string(t.height_map_frames()) + " frames, coverage " +
            std::to_string(t.height_map_coverage()) + "): " + map;
    return {{"height map", map},
            {"optics", "given: aperture_radius_um option " + std::to_string(o_.aperture_radius_um) + " um"},
            {"camera_T_stage", t.camera_t_stage_source()}};
  }

  // SUP_POSITION: the shipped loop (RunPosition) over io_, then the report.
  void RunPosition(const msg::SupervisorRequest& req, msg::SupervisorReply* rep) {
    const auto t0 = dds::Clock::now();
    const PositionOptions po = LoopOptions(req);
    Teach teach;
    teach.desired = cv::Mat(static_cast<int>(desired_.height()), static_cast<int>(desired_.width()), CV_8UC1,
                            desired_.pixels().data())
                        .clone();
    teach.g_desired = g_desired_;
    teach.g_peak_offset_um = g_peak_offset_um_;
    teach.depth_of_field_um = DepthOfFieldUm(desired_);
    teach.goal_pose = goal_truth_;
    auto run = supervisor::RunPosition(*io_, po, teach);
    if (!run.ok()) throw RunStopped{run.status()};
    HybridOptions ho = po.hybrid;
    ho.depth_of_field_um = teach.depth_of_field_um;
    RunReport report;
    report.title = std::string("semvs hybrid 6-DoF positioning (") + ToString(po.mode) + " mode)";
    report.scenario = o_.scenario;
    report.thesis = ThesisFiguresFor(o_.scenario);
    report.config_yaml = ReportConfig(po, ho);
    report.priors = ReportPriors();
    report.priors_note = o_.priors_note;
    report.desired = teach.desired;
    report.initial = run->initial;
    report.error_images = run->error_images;
    report.history = run->history;
    report.converged = run->converged;
    report.outcome = ToString(run->outcome);
    report.wall_s = std::chrono::duration<double>(dds::Clock::now() - t0).count();
    const std::string dir = NextRunDir(o_.report_dir);
    auto index = WriteReport(report, dir);
    for (const auto& gone : PruneReports(o_.report_dir, o_.retention))
      spdlog::info("supervisor: removed the old report {} (retention: {} runs, {} MB)", gone,
                   o_.retention.keep_runs, o_.retention.max_total_mb);
    FillReply(po, *run, index.ok() ? *index : index.status().ToString(), rep);
  }

  static void FillReply(const PositionOptions& po, const RunSummary& run, const std::string& report,
                        msg::SupervisorReply* rep) {
    std::string rest_note;
    if (po.mode == Mode::kContinuous) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "; loop period %.0f ms, stage at rest %.0f ms after the last frame",
                    run.period_s * 1e3, run.rest.halt_ms);
      rest_note = buf;
    }
    rep->converged(run.converged);
    rep->iterations(static_cast<uint32_t>(run.iterations));
    if (run.final_error) rep->final_error(dds::ToMsg(*run.final_error));
    for (const StageVisit& v : run.stages) {
      rep->stages().push_back(ToMsg(v.stage));
      rep->stage_first_iteration().push_back(static_cast<uint32_t>(v.first_iteration));
    }
    rep->loop_period_s(run.period_s);
    rep->status().code(run.converged ? msg::REPLY_OK : msg::REPLY_ERROR);
    rep->status().message(std::string(ToString(run.outcome)) + " after " + std::to_string(run.iterations) +
                          " iterations (" + ToString(po.mode) + " mode" + rest_note + "); report " + report);
  }

  // A run that ended with the stage already stopped by the loop.
  struct RunStopped {
    Status status;
  };

  Options o_;
  std::unique_ptr<dds::HealthMonitor> health_;
  std::unique_ptr<DdsPositionIo> io_;
  std::unique_ptr<dds::Client<msg::AutofocusRequest, msg::AutofocusReply>> autofocus_;
  std::unique_ptr<dds::Client<msg::CalibrationRequest, msg::CalibrationReply>> calibration_;
  std::unique_ptr<dds::Client<msg::DfdRequest, msg::DfdReply>> dfd_;
  std::unique_ptr<dds::Client<msg::ColumnCommand, msg::ColumnReply>> imaging_command_;
  std::unique_ptr<dds::Reader<msg::ColumnState>> column_state_;
  std::unique_ptr<dds::Reader<msg::DepthMap>> depth_map_;
  std::optional<msg::ColumnState> column_;  // the latest imaging column state seen
  std::unique_ptr<dds::Server<msg::SupervisorRequest, msg::SupervisorReply>> server_;
  std::thread worker_;
  std::atomic<bool> busy_{false}, abort_{false};
  std::vector<std::string> watched_;  // services the run in progress needs (set before it starts)
  bool taught_ = false;
  msg::Frame desired_;
  msg::SupervisorReply teach_reply_;  // the last TEACH's priors (height_map_*, camera_t_stage_source)
  double g_desired_ = 0;
  double g_peak_offset_um_ = 0;       // measured at teach (MeasureGPeak)
  std::optional<Pose6> goal_truth_;
};

}  // namespace
}  // namespace semvs::supervisor

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "supervisor", "semvs supervisor: the hybrid 6-DoF positioning pipeline",
                                 [] { return std::make_unique<semvs::supervisor::SupervisorService>(); });
}
