// semvs-calibration: the DDS adapter around the calibration core.
//
//  - rt/semvs/calibration/request_request (CalibrationRequest) → a reply
//    REPLY_ACCEPTED at once, then REPLY_OK with the result (or REFUSED/ERROR
//    with the reason; nothing is published then). One calibration at a time.
//    The request either names `images_dir` (+ `pattern`), or has the service
//    drive the stage through the §2.6 pose set and grab a frame at each pose:
//      backend "topics": rt/semvs/stage/command (MOVE_ABSOLUTE, wait DONE),
//                        rt/semvs/imaging/grab (1 frame, rt/semvs/imaging/frame);
//      backend "sim":    the embedded simulator in-process (no other service).
//  - rt/semvs/calibration/result (CalibrationResult, "state": reliable,
//    keep last 1, transient local): the latest valid result, also stored in
//    `store` (JSON) and republished from there at start, so late joiners and
//    a restarted service still have it.
//  - A request with `hand_eye` set runs the hand-eye calibration instead
//    (hand_eye.h): relative stage moves from the current pose, a frame at
//    each, registered against the first; the result (c_R_F, pixel size,
//    covariance) goes to rt/semvs/calibration/hand_eye ("state") and to
//    `hand_eye_store`, republished at start the same way.
#include <CLI/CLI.hpp>

#include <atomic>
#include <filesystem>
#include <memory>
#include <thread>

#include "Calibration.h"
#include "CalibrationPubSubTypes.h"
#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/hand_eye_json.h"
#include "semvs/calibration/sim_hand_eye.h"
#include "semvs/calibration/image_views.h"
#include "semvs/calibration/json.h"
#include "semvs/calibration/sim_capture.h"
#include "semvs/common/log.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "calibration_msg.h"
#include "calibration_options.h"
#include "result_store.h"
#include "calibration_job.h"
#include "topics_capture.h"

namespace semvs::calibration {
namespace {

class CalibrationService : public dds::ManagedService {
 public:
  CalibrationService() : ManagedService("calibration") {}
  ~CalibrationService() override { JoinWorker(); }

  void AddCliOptions(CLI::App& app) override {
    app.add_option("--store", cli_store_, "result file (overrides the config)");
    app.add_option("--backend", cli_backend_, "topics | sim (overrides the config)");
  }

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    options_ = ServiceOptionTable().Read(config);  // an InputError becomes InvalidInput in ManagedService::Configure
    if (!cli_store_.empty()) options_.store = cli_store_;
    if (!cli_backend_.empty()) options_.backend = cli_backend_;
    if (options_.store.empty()) {
      const char* home = std::getenv("HOME");
      options_.store = std::string(home ? home : "/tmp") + "/.local/state/semvs/calibration.json";
    }
    if (options_.hand_eye_store.empty()) {
      const std::filesystem::path p(options_.store);
      options_.hand_eye_store = (p.parent_path() / (p.stem().string() + ".hand_eye.json")).string();
    }
    std::string why;
    if (!options_.IsValid(&why)) return InvalidInput(why);
    try {
      scenario_ = sim::LoadScenario(options_.rig_scenario);
    } catch (const InputError& e) {
      return InvalidInput(std::string("rig_scenario: ") + e.what());
    }
    if (RigFields(scenario_).empty())
      return InvalidInput("rig_scenario '" + options_.rig_scenario + "' has no chessboard rig");
    if (options_.magnification > 0) scenario_.column.magnification = options_.magnification;

    if (Status s = MakeEntities(); !s.ok()) return s;
    RestoreStored();
    RestoreStoredHandEye();
    return Status::Ok();
  }

  Status MakeEntities() {
    dds_ = std::make_unique<DdsEntities>();
    dds_->result = participant().MakeWriter<msg::CalibrationResult>(dds::topics::kCalibrationResult, dds::qos::kState);
    if (options_.backend == "topics") {
      dds_->topics = std::make_unique<TopicsCapture>(participant(), options_.move_timeout_s, options_.grab_timeout_s,
                                                     cancel_);
    } else {
      microscope_ = std::make_unique<sim::Microscope>(scenario_);
      try {
        hand_eye_scene_ = options_.hand_eye_scenario.empty() ? scenario_ : sim::LoadScenario(options_.hand_eye_scenario);
      } catch (const InputError& e) {
        return InvalidInput(std::string("hand_eye_scenario: ") + e.what());
      }
      hand_eye_microscope_ = std::make_unique<sim::Microscope>(hand_eye_scene_);
    }
    dds_->hand_eye = participant().MakeWriter<msg::HandEyeResult>(dds::topics::kCalibrationHandEye, dds::qos::kState);
    dds_->server = std::make_unique<dds::Server<msg::CalibrationRequest, msg::CalibrationReply>>(
        participant(), dispatcher(), dds::topics::kCalibrationRequest,
        [this](const msg::CalibrationRequest& req, msg::CalibrationReply* rep) { OnRequest(req, rep); });
    return Status::Ok();
  }

  void OnDeactivate() override {
    cancel_ = true;
    JoinWorker();
  }

  void OnShutdown() override {
    cancel_ = true;
    JoinWorker();
    dds_.reset();
  }

 private:
  // A stored result (previous run, or before a restart) is published again.
  void RestoreStored() {
    auto j = LoadStoredJson(options_.store);
    if (!j.ok() || !j->has_value()) {
      if (!j.ok()) ReportError("stored calibration " + options_.store + " " + j.status().message());
      return;
    }
    auto r = CalibrationResultFromJson(**j);
    if (!r.ok()) {
      ReportError("stored calibration " + options_.store + " ignored: " + r.status().message());
      return;
    }
    dds_->result->Write(ToMsg(r.value(), (*j)->value("magnification", 0.0)));
    spdlog::info("republished the stored calibration from {}", options_.store);
  }

  void RestoreStoredHandEye() {
    auto j = LoadStoredJson(options_.hand_eye_store);
    if (!j.ok() || !j->has_value()) {
      if (!j.ok()) ReportError("stored hand-eye " + options_.hand_eye_store + " " + j.status().message());
      return;
    }
    Result<HandEyeResult> r = Failed("no hand_eye key");
    try {
      r = HandEyeFromJson((*j)->at("hand_eye"));
    } catch (const std::exception& e) {
      r = Failed(e.what());
    }
    if (!r.ok()) {
      ReportError("stored hand-eye " + options_.hand_eye_store + " ignored: " + r.status().message());
      return;
    }
    dds_->hand_eye->Write(ToMsg(r.value(), (*j)->value("magnification", 0.0), NominalCameraRStage()));
    spdlog::info("republished the stored hand-eye calibration from {}", options_.hand_eye_store);
  }

  // The services' nominal c_R_F (sim.h convention: X_c = x_F, Y_c = −y_F).
  static Eigen::Matrix3d NominalCameraRStage() { return sim::DefaultCameraTStage(10.0).linear(); }

  void OnRequest(const msg::CalibrationRequest& m, msg::CalibrationReply* rep) {
    SEMVS_THROW_UNLESS(!busy_, "a calibration is already running");
    const CalibrationJobRequest req = FromMsg(m);
    Job job;
    job.req = req;
    if (req.hand_eye) SEMVS_THROW_UNLESS(req.images_dir.empty(), "hand_eye drives the stage: images_dir must be empty");
    job.options.model = ParseOr(ParseProjectionModel(req.model.empty() ? options_.model : req.model));
    job.options.distortion =
        ParseOr(DistortionTerms::Parse(req.distortion.empty() ? options_.distortion : req.distortion));
    job.views = req.views == 0 ? options_.views : req.views;
    SEMVS_THROW_UNLESS(job.views >= 3 && job.views <= 12, "views must be in [3, 12]");
    if (!req.pattern.empty()) job.pattern = ParseOr(PatternSpec::Parse(req.pattern));
    if (!req.images_dir.empty()) {
      SEMVS_THROW_UNLESS(job.pattern.has_value(), "images_dir needs a pattern chessboard:COLSxROWS:SQUARE_UM");
      SEMVS_THROW_UNLESS(std::filesystem::is_directory(req.images_dir),
                         "images_dir '" << req.images_dir << "' is not a directory");
    }
    dds::SetReplyStatus(rep, m.id(), msg::REPLY_ACCEPTED, "calibrating");
    pending_ = m;
    busy_ = true;
    cancel_ = false;
    JoinWorker();
    worker_ = std::thread([this, job, backend = Backend()] {
      Finished f = RunJob(job, backend);
      dispatcher().Post([this, f = std::move(f)] { Finish(f); });
    });
  }

  template <typename T>
  static T ParseOr(Result<T> r) {
    SEMVS_THROW_UNLESS(r.ok(), r.status().message());
    return std::move(r).value();
  }

  JobBackend Backend() {
    JobBackend b;
    b.sim = options_.backend == "sim";
    b.rz_span_deg = options_.rz_span_deg;
    b.hand_eye.xy_move_px = options_.hand_eye_xy_move_px;
    b.hand_eye.z_move_px = options_.hand_eye_z_move_px;
    b.scenario = &scenario_;
    b.microscope = microscope_.get();
    b.hand_eye_scene = &hand_eye_scene_;
    b.hand_eye_microscope = hand_eye_microscope_.get();
    b.topics = dds_->topics.get();
    return b;
  }

  // Dispatcher thread: publish (valid results only), store, reply.
  void Finish(const Finished& f) {
    JoinWorker();
    busy_ = false;
    msg::CalibrationReply rep;
    if (!f.status.ok()) {
      std::string message = f.status.message();
      if (!f.rejected.empty()) message += " (first rejected view: " + f.rejected.front() + ")";
      dds::SetReplyStatus(&rep, pending_.id(), f.status.code() == StatusCode::kInvalidInput ? msg::REPLY_REFUSED
                                                                                             : msg::REPLY_ERROR,
                          message);
      ReportError((f.hand_eye ? "hand-eye calibration failed: " : "calibration failed: ") + message);
      dds_->server->Reply(pending_, rep);
      return;
    }
    if (f.hand_eye_result) {
      FinishHandEye(f, &rep);
      return;
    }
    const msg::CalibrationResult m = ToMsg(*f.result, f.magnification);
    nlohmann::json j = ToJson(*f.result);
    j["magnification"] = f.magnification;
    j["rejected"] = f.rejected;
    if (Status s = StoreJson(options_.store, j); !s.ok())
      ReportError("could not store the calibration in " + options_.store + ": " + s.message());
    dds_->result->Write(m);
    ReportOk();
    dds::SetReplyStatus(&rep, pending_.id(), msg::REPLY_OK, "");
    rep.result(m);
    dds_->server->Reply(pending_, rep);
    spdlog::info("calibrated: {} px {:.6g} py {:.6g} rms {:.3f} px over {} views", m.model(), m.px(), m.py(),
                 m.rms_px(), f.result->views.size());
  }

  // Dispatcher thread: store, publish (transient local), reply.
  void FinishHandEye(const Finished& f, msg::CalibrationReply* rep) {
    const msg::HandEyeResult m = ToMsg(*f.hand_eye_result, f.magnification, NominalCameraRStage());
    nlohmann::json j;
    j["hand_eye"] = HandEyeToJson(*f.hand_eye_result, NominalCameraRStage());
    j["magnification"] = f.magnification;
    j["not_registered"] = f.rejected;
    if (Status s = StoreJson(options_.hand_eye_store, j); !s.ok())
      ReportError("could not store the hand-eye result in " + options_.hand_eye_store + ": " + s.message());
    dds_->hand_eye->Write(m);
    ReportOk();
    dds::SetReplyStatus(rep, pending_.id(), msg::REPLY_OK, "");
    rep->hand_eye(m);
    dds_->server->Reply(pending_, *rep);
    const auto& e = j["hand_eye"]["error_vs_nominal"];
    spdlog::info("hand-eye: rotation vs nominal rx {:.4f} ry {:.4f} rz {:.4f} deg, p {:.5f} {:.5f} px/um, rms {:.3f} px "
                 "over {} moves",
                 e["rx_deg"].get<double>(), e["ry_deg"].get<double>(), e["rz_deg"].get<double>(), m.px_per_um_x(),
                 m.px_per_um_y(), m.rms_px(), m.moves_used());
  }

  void JoinWorker() {
    if (worker_.joinable() && worker_.get_id() != std::this_thread::get_id()) worker_.join();
  }

  ServiceOptions options_;
  std::string cli_store_, cli_backend_;
  sim::Scenario scenario_;
  std::unique_ptr<sim::Microscope> microscope_;
  sim::Scenario hand_eye_scene_;
  std::unique_ptr<sim::Microscope> hand_eye_microscope_;
  // Every DDS entity of the adapter, made in MakeEntities, dropped at once in OnShutdown.
  struct DdsEntities {
    std::unique_ptr<dds::Writer<msg::CalibrationResult>> result;
    std::unique_ptr<dds::Writer<msg::HandEyeResult>> hand_eye;
    std::unique_ptr<dds::Server<msg::CalibrationRequest, msg::CalibrationReply>> server;
    std::unique_ptr<TopicsCapture> topics;  // backend "topics" only (worker thread)
  };
  std::unique_ptr<DdsEntities> dds_;
  msg::CalibrationRequest pending_;  // the request being run (one at a time)
  std::thread worker_;
  bool busy_ = false;
  std::atomic<bool> cancel_{false};
};

}  // namespace
}  // namespace semvs::calibration

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "calibration",
                                 "SEM calibration service (thesis ch. 2): drives the stage, grabs, calibrates",
                                 [] { return std::make_unique<semvs::calibration::CalibrationService>(); },
                                 semvs::calibration::ServiceOptionTable().Help());
}
