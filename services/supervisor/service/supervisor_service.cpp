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
#include "supervisor_teach.h"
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
    // Every blocking call of a run ends within ~0.1 s of a required service's
    // loss (its health liveliness, 1 s lease) or an abort, instead of waiting
    // out its timeout; not while the stage is being stopped (best effort).
    io_ = std::make_unique<DdsPositionIo>(p, o_, *health_, [this] { Check(); });
    const auto check = [this] { Check(); };
    teacher_ = std::make_unique<Teacher>(p, o_, *io_, *health_, check);
    autofocus_->SetWaitCheck(check);
    calibration_->SetWaitCheck(check);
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
    teacher_.reset();
    io_.reset();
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
    // An enum value outside the IDL's is refused here (InputError), UNSET is the service's.
    const std::optional<Law> law = req.kind() == msg::SUP_POSITION ? LawFromMsg(req.law()) : std::nullopt;
    if (req.kind() == msg::SUP_POSITION) ModeFromMsg(req.mode());
    if (worker_.joinable()) worker_.join();
    // Bring-up check, in the declared order. A service that just started may
    // not have been discovered yet: allow it a short discovery window.
    std::vector<std::string> need = o_.required;
    if (req.kind() == msg::SUP_AUTOFOCUS) need.push_back("autofocus");
    if (req.kind() == msg::SUP_CALIBRATE) need.push_back("calibration");
    if (law == Law::kPose) need.push_back("tracker");
    if (req.kind() == msg::SUP_TEACH && o_.teach_depth_map == "on") {
      SEMVS_THROW_UNLESS(health_->WaitHealthy("dfd", 15s),
                         "teach_depth_map is on but the dfd service is not running (it measures the height map)");
      need.push_back("dfd");
    }
    for (const auto& s : need)
      SEMVS_THROW_UNLESS(health_->WaitHealthy(s, 15s), "required service '" << s << "' is not running or not healthy");
    if (req.kind() == msg::SUP_POSITION) SEMVS_THROW_UNLESS(goal_, "no goal taught: send SUP_TEACH first");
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
      if (e.status.code() != StatusCode::kCancelled) PublishStatus("fault", rep.status().message());
    } catch (const RunAborted& e) {
      const double halt_ms = StopStage(e.what());
      rep.status().code(msg::REPLY_CANCELLED);
      rep.status().message(std::string(e.what()) + "; " + HaltText(halt_ms));
    } catch (const std::exception& e) {
      const double halt_ms = StopStage(e.what());
      rep.status().code(msg::REPLY_ERROR);
      rep.status().message(std::string("fault: ") + e.what() + "; " + HaltText(halt_ms));
      PublishStatus("fault", rep.status().message());
    }
    rep.wall_s(std::chrono::duration<double>(dds::Clock::now() - t0).count());
    // Samples from writers other than the bound services' (issue 19): named
    // in the reply, so a stray participant is visible, never obeyed.
    if (const std::string ignored = io_->IgnoredReport(); !ignored.empty())
      rep.status().message(rep.status().message() + " [ignored: " + ignored + "]");
    spdlog::info("{}", rep.status().message());
    return rep;
  }

  // Fails the run if a service it needs is gone or an abort was asked for.
  void Check() {
    if (abort_) throw RunAborted("aborted by request");
    for (const auto& s : watched_)
      if (const std::string why = health_->WhyNotHealthy(s); !why.empty())
        throw std::runtime_error("required service '" + s + "' " + why);
  }

  // Stops the stage (io_->StopStageMs) and says how long it took.
  double StopStage(const std::string& reason) { return io_->StopStageMs(reason); }

  static std::string HaltText(double halt_ms) { return supervisor::HaltText(StopReport{halt_ms, std::nullopt}); }

  // A status outside the loop's iterations (teach, autofocus, faults).
  void PublishStatus(const std::string& phase, const std::string& message) { io_->PublishStatus(phase, 0, {}, message); }

  void RunAutofocus(msg::SupervisorReply* rep) {
    PublishStatus("autofocus", "autofocus (" + o_.autofocus_method + ")");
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

  // SUP_TEACH (supervisor_teach.cpp): what later POSITION runs servo to.
  void RunTeach(msg::SupervisorReply* rep) {
    goal_.reset();
    TaughtGoal g = teacher_->Teach(rep);
    goal_ = std::move(g);
    teach_reply_ = *rep;
  }

  // Forwards to semvs-calibration: it drives the stage through its rig pose
  // set (docs/calibration.md) and grabs from imaging. The model is the
  // running scenario's; the chessboard field is chosen by the calibration
  // service from its rig and the frames' pixel size. The stage is brought
  // back to where it was, so a taught goal and a following POSITION hold.
  void RunCalibrate(msg::SupervisorReply* rep) {
    const std::string model = teacher_->ImagingModel();
    PublishStatus("calibrate", "calibrating (" + (model.empty() ? "default" : model) + " model)");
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
    po.mode = ModeFromMsg(req.mode()).value_or(o_.mode);  // checked when the request came in
    po.law = LawFromMsg(req.law()).value_or(Law::kHybrid);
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
            {"optics", t.optics_source() + " (depth of field " + std::to_string(t.optics_depth_of_field_um()) +
                           " um at the goal)"},
            {"camera_T_stage", t.camera_t_stage_source()}};
  }

  // SUP_POSITION: the shipped loop (RunPosition) over io_, then the report.
  void RunPosition(const msg::SupervisorRequest& req, msg::SupervisorReply* rep) {
    const auto t0 = dds::Clock::now();
    const PositionOptions po = LoopOptions(req);
    const std::string resent = teacher_->EnsureServoHasGoal(&*goal_);
    if (!resent.empty()) spdlog::info("supervisor: {}", resent);
    const TaughtGoal& g = *goal_;
    Teach teach;
    teach.desired = cv::Mat(static_cast<int>(g.desired.height()), static_cast<int>(g.desired.width()), CV_8UC1,
                            const_cast<uint8_t*>(g.desired.pixels().data()))
                        .clone();
    teach.g_desired = g.g_desired;
    teach.g_peak_offset_um = g.g_peak_offset_um;
    teach.depth_of_field_um = g.optics.depth_of_field_um;  // learned at teach, or the configured aperture's
    teach.goal_pose = g.goal_pose;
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
    if (!resent.empty()) rep->status().message(rep->status().message() + "; " + resent);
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

  Options o_;
  std::unique_ptr<dds::HealthMonitor> health_;
  std::unique_ptr<DdsPositionIo> io_;
  std::unique_ptr<dds::Client<msg::AutofocusRequest, msg::AutofocusReply>> autofocus_;
  std::unique_ptr<dds::Client<msg::CalibrationRequest, msg::CalibrationReply>> calibration_;
  std::unique_ptr<Teacher> teacher_;
  std::unique_ptr<dds::Server<msg::SupervisorRequest, msg::SupervisorReply>> server_;
  std::thread worker_;
  std::atomic<bool> busy_{false}, abort_{false};
  std::vector<std::string> watched_;  // services the run in progress needs (set before it starts)
  std::optional<TaughtGoal> goal_;     // the last TEACH's (none: POSITION refused)
  msg::SupervisorReply teach_reply_;  // the last TEACH's priors (height_map_*, optics_*, camera_t_stage_source)
};

}  // namespace
}  // namespace semvs::supervisor

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "supervisor", "semvs supervisor: the hybrid 6-DoF positioning pipeline",
                                 [] { return std::make_unique<semvs::supervisor::SupervisorService>(); },
                                 semvs::supervisor::OptionsTable().Help());
}
