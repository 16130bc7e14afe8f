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
#include <fstream>
#include <memory>
#include <thread>

#include "Calibration.h"
#include "CalibrationPubSubTypes.h"
#include "Imaging.h"
#include "ImagingPubSubTypes.h"
#include "Stage.h"
#include "StagePubSubTypes.h"
#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/hand_eye_json.h"
#include "semvs/calibration/sim_hand_eye.h"
#include "semvs/calibration/image_views.h"
#include "semvs/calibration/json.h"
#include "semvs/calibration/sim_capture.h"
#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "hand_eye_msg.h"

namespace semvs::calibration {
namespace {

struct ServiceOptions {
  std::string backend = "topics";          // topics | sim
  std::string rig_scenario = "calibration-rig";  // rig layout (and the sim backend's scene)
  std::string store = "";                  // result file; "" = $HOME/.local/state/semvs/calibration.json
  int views = 8;
  std::string model = "parallel";
  std::string distortion = "none";
  double move_timeout_s = 30;
  double grab_timeout_s = 20;
  double magnification = 0;                // sim backend: 0 = the scenario's
  double rz_span_deg = 15;                 // rotations about z in [0, span]: the hexapod's θz travel
  // Hand-eye: result file ("" = `store` with .hand_eye.json), the sim
  // backend's scene ("" = rig_scenario) and the move lengths.
  std::string hand_eye_store = "";
  std::string hand_eye_scenario = "";
  double hand_eye_xy_move_px = 80;
  double hand_eye_z_move_px = 80;

  bool IsValid(std::string* why) const {
    auto fail = [why](const std::string& m) {
      *why = m;
      return false;
    };
    if (backend != "topics" && backend != "sim") return fail("backend must be topics or sim");
    if (views < 3 || views > 12) return fail("views must be in [3, 12]");
    if (!ParseProjectionModel(model).ok()) return fail("model must be parallel or perspective");
    if (!DistortionTerms::Parse(distortion).ok()) return fail("distortion: comma list of radial, skew, spiral");
    if (!(move_timeout_s > 0) || !(grab_timeout_s > 0)) return fail("timeouts must be > 0");
    if (magnification < 0) return fail("magnification must be >= 0");
    if (!(rz_span_deg > 0 && rz_span_deg <= 40)) return fail("rz_span_deg must be in (0, 40]");
    if (!(hand_eye_xy_move_px > 0 && hand_eye_xy_move_px <= 150) || !(hand_eye_z_move_px > 0 && hand_eye_z_move_px <= 400))
      return fail("hand_eye_xy_move_px must be in (0, 150], hand_eye_z_move_px in (0, 400]");
    return true;
  }
};

ServiceOptions ReadOptions(const YAML::Node& node) {
  ServiceOptions o;
  RejectUnknownKeys(node, {"backend", "rig_scenario", "store", "views", "model", "distortion", "move_timeout_s",
                           "grab_timeout_s", "magnification", "rz_span_deg", "hand_eye_store", "hand_eye_scenario",
                           "hand_eye_xy_move_px", "hand_eye_z_move_px"},
                    "calibration");
  ReadOpt(node, "backend", &o.backend);
  ReadOpt(node, "rig_scenario", &o.rig_scenario);
  ReadOpt(node, "store", &o.store);
  ReadOpt(node, "views", &o.views);
  ReadOpt(node, "model", &o.model);
  ReadOpt(node, "distortion", &o.distortion);
  ReadOpt(node, "move_timeout_s", &o.move_timeout_s);
  ReadOpt(node, "grab_timeout_s", &o.grab_timeout_s);
  ReadOpt(node, "magnification", &o.magnification);
  ReadOpt(node, "rz_span_deg", &o.rz_span_deg);
  ReadOpt(node, "hand_eye_store", &o.hand_eye_store);
  ReadOpt(node, "hand_eye_scenario", &o.hand_eye_scenario);
  ReadOpt(node, "hand_eye_xy_move_px", &o.hand_eye_xy_move_px);
  ReadOpt(node, "hand_eye_z_move_px", &o.hand_eye_z_move_px);
  return o;
}

msg::CalibrationResult ToMsg(const CalibrationResult& r, double magnification) {
  msg::CalibrationResult m;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.valid(true);
  m.model(ToString(r.model));
  m.magnification(magnification);
  m.px(r.intrinsics.px);
  m.py(r.intrinsics.py);
  m.u0(r.intrinsics.u0);
  m.v0(r.intrinsics.v0);
  m.k1(r.intrinsics.k1);
  m.skew(r.intrinsics.skew);
  m.s1(r.intrinsics.s1);
  m.s2(r.intrinsics.s2);
  m.rms_px(r.rms_px);
  std::vector<double> view_rms;
  for (const auto& v : r.views) view_rms.push_back(v.rms_px);
  m.view_rms_px(view_rms);
  // Row-major over the estimated parameters, in IntrinsicIndex order
  // (px, py, [u0, v0], [k1], [skew], [s1, s2]).
  std::vector<double> cov(r.covariance.data(), r.covariance.data() + r.covariance.size());
  m.covariance(cov);
  return m;
}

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
    options_ = ReadOptions(config);  // an InputError becomes InvalidInput in ManagedService::Configure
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

    result_ = participant().MakeWriter<msg::CalibrationResult>(dds::topics::kCalibrationResult, dds::qos::kState);
    if (options_.backend == "topics") {
      stage_ = std::make_unique<dds::Client<msg::StageCommand, msg::StageReply>>(participant(),
                                                                                 dds::topics::kStageCommand);
      grab_ = std::make_unique<dds::Client<msg::GrabRequest, msg::ColumnReply>>(participant(),
                                                                               dds::topics::kImagingGrab);
      frames_ = participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    } else {
      microscope_ = std::make_unique<sim::Microscope>(scenario_);
      try {
        hand_eye_scene_ = options_.hand_eye_scenario.empty() ? scenario_ : sim::LoadScenario(options_.hand_eye_scenario);
      } catch (const InputError& e) {
        return InvalidInput(std::string("hand_eye_scenario: ") + e.what());
      }
      hand_eye_microscope_ = std::make_unique<sim::Microscope>(hand_eye_scene_);
    }
    hand_eye_ = participant().MakeWriter<msg::HandEyeResult>(dds::topics::kCalibrationHandEye, dds::qos::kState);
    server_ = std::make_unique<dds::Server<msg::CalibrationRequest, msg::CalibrationReply>>(
        participant(), dispatcher(), dds::topics::kCalibrationRequest,
        [this](const msg::CalibrationRequest& req, msg::CalibrationReply* rep) { OnRequest(req, rep); });
    RestoreStored();
    RestoreStoredHandEye();
    return Status::Ok();
  }

  void OnDeactivate() override {
    cancel_ = true;
    JoinWorker();
  }

  void OnShutdown() override {
    cancel_ = true;
    JoinWorker();
    server_.reset();
    frames_.reset();
    grab_.reset();
    stage_.reset();
    hand_eye_.reset();
    result_.reset();
  }

 private:
  // A stored result (previous run, or before a restart) is published again.
  void RestoreStored() {
    std::ifstream in(options_.store);
    if (!in) return;
    try {
      const nlohmann::json j = nlohmann::json::parse(in);
      auto r = CalibrationResultFromJson(j);
      if (!r.ok()) {
        ReportError("stored calibration " + options_.store + " ignored: " + r.status().message());
        return;
      }
      result_->Write(ToMsg(r.value(), j.value("magnification", 0.0)));
      spdlog::info("republished the stored calibration from {}", options_.store);
    } catch (const std::exception& e) {
      ReportError("stored calibration " + options_.store + " unreadable: " + e.what());
    }
  }

  void RestoreStoredHandEye() {
    std::ifstream in(options_.hand_eye_store);
    if (!in) return;
    try {
      const nlohmann::json j = nlohmann::json::parse(in);
      auto r = HandEyeFromJson(j.at("hand_eye"));
      if (!r.ok()) {
        ReportError("stored hand-eye " + options_.hand_eye_store + " ignored: " + r.status().message());
        return;
      }
      hand_eye_->Write(ToMsg(r.value(), j.value("magnification", 0.0), NominalCameraRStage()));
      spdlog::info("republished the stored hand-eye calibration from {}", options_.hand_eye_store);
    } catch (const std::exception& e) {
      ReportError("stored hand-eye " + options_.hand_eye_store + " unreadable: " + e.what());
    }
  }

  // The services' nominal c_R_F (sim.h convention: X_c = x_F, Y_c = −y_F).
  static Eigen::Matrix3d NominalCameraRStage() { return sim::DefaultCameraTStage(10.0).linear(); }

  void OnRequest(const msg::CalibrationRequest& req, msg::CalibrationReply* rep) {
    SEMVS_THROW_UNLESS(!busy_, "a calibration is already running");
    Job job;
    job.req = req;
    if (req.hand_eye())
      SEMVS_THROW_UNLESS(req.images_dir().empty(), "hand_eye drives the stage: images_dir must be empty");
    job.options.model = ParseOr(ParseProjectionModel(req.model().empty() ? options_.model : req.model()));
    job.options.distortion =
        ParseOr(DistortionTerms::Parse(req.distortion().empty() ? options_.distortion : req.distortion()));
    job.views = req.views() == 0 ? options_.views : static_cast<int>(req.views());
    SEMVS_THROW_UNLESS(job.views >= 3 && job.views <= 12, "views must be in [3, 12]");
    if (!req.pattern().empty()) job.pattern = ParseOr(PatternSpec::Parse(req.pattern()));
    if (!req.images_dir().empty()) {
      SEMVS_THROW_UNLESS(job.pattern.has_value(), "images_dir needs a pattern chessboard:COLSxROWS:SQUARE_UM");
      SEMVS_THROW_UNLESS(std::filesystem::is_directory(req.images_dir()),
                         "images_dir '" << req.images_dir() << "' is not a directory");
    }
    dds::SetReplyStatus(rep, req.id(), msg::REPLY_ACCEPTED, "calibrating");
    busy_ = true;
    cancel_ = false;
    JoinWorker();
    worker_ = std::thread([this, job] {
      Finished f = Run(job);
      dispatcher().Post([this, f = std::move(f)] { Finish(f); });
    });
  }

  template <typename T>
  static T ParseOr(Result<T> r) {
    SEMVS_THROW_UNLESS(r.ok(), r.status().message());
    return std::move(r).value();
  }

  struct Job {
    msg::CalibrationRequest req;
    CalibrationOptions options;
    int views = 8;
    std::optional<PatternSpec> pattern;
  };
  struct Finished {
    msg::CalibrationRequest req;
    Status status;
    std::optional<CalibrationResult> result;
    std::optional<HandEyeResult> hand_eye;
    double magnification = 0;
    std::vector<std::string> rejected;
  };

  // Worker thread: no DDS entity of the dispatcher is touched here except the
  // clients and the frame reader, which only this thread uses.
  Finished Run(const Job& job) {
    Finished f;
    f.req = job.req;
    std::vector<ViewObservation> views;
    try {
      if (job.req.hand_eye()) {
        auto moves = options_.backend == "sim" ? HandEyeMovesSim(&f) : HandEyeMovesThroughTopics(&f);
        if (!moves.ok()) {
          f.status = moves.status();
          return f;
        }
        auto r = EstimateHandEye(moves.value());
        if (!r.ok()) {
          f.status = r.status();
          return f;
        }
        f.hand_eye = std::move(r).value();
        f.status = Status::Ok();
        return f;
      }
      if (!job.req.images_dir().empty()) {
        DetectOptions det;
        det.allow_larger = false;
        auto iv = LoadImageViews(job.req.images_dir(), "", {*job.pattern}, det);
        if (!iv.ok()) {
          f.status = iv.status();
          return f;
        }
        views = iv->views;
        f.rejected = iv->rejected;
      } else if (options_.backend == "sim") {
        SimCaptureOptions cap;
        cap.views = job.views;
        cap.seed = scenario_.seed;
        cap.rz_span_deg = options_.rz_span_deg;
        auto c = CaptureRigViews(*microscope_, scenario_.column, cap);
        if (!c.ok()) {
          f.status = c.status();
          return f;
        }
        views = c->views;
        f.rejected = c->rejected;
        f.magnification = scenario_.column.magnification;
      } else {
        auto c = CaptureThroughTopics(job, &f);
        if (!c.ok()) {
          f.status = c.status();
          return f;
        }
        views = std::move(c).value();
      }
      auto r = Calibrate(views, job.options);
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

  Result<std::vector<ViewObservation>> CaptureThroughTopics(const Job& job, Finished* f) {
    using std::chrono::milliseconds;
    const milliseconds move_timeout(static_cast<int64_t>(options_.move_timeout_s * 1000));
    const milliseconds grab_timeout(static_cast<int64_t>(options_.grab_timeout_s * 1000));
    // The field is chosen from the nominal pixel size of a first frame.
    auto first = Grab(grab_timeout);
    if (!first.ok()) return first.status();
    f->magnification = first->magnification;
    SEMVS_THROW_UNLESS(first->pixel_size_um > 0, "frames carry no pixel size: cannot choose the rig field");
    const double nominal_px_per_um = 1.0 / first->pixel_size_um;
    auto field = ChooseRigField(RigFields(scenario_), nominal_px_per_um, first->image.cols, first->image.rows);
    if (!field.ok()) return field.status();
    const PatternSpec full = field->Pattern();
    const PatternSpec minimum{std::max(3, full.cols - 3), std::max(3, full.rows - 2), full.square_um};
    std::vector<ViewObservation> views;
    int i = 0;
    for (const Pose6& pose : RigStagePoses(field.value(), job.views, options_.rz_span_deg)) {
      if (cancel_) return Cancelled("calibration cancelled");
      auto frame = MoveAndGrab(pose, move_timeout, grab_timeout);
      if (!frame.ok()) return frame.status();
      const std::string name = "pose " + std::to_string(i++);
      auto v = DetectChessboard(frame->image, {full}, DetectOptions{}, nominal_px_per_um, name);
      if (!v.ok()) v = DetectChessboard(frame->image, {minimum}, DetectOptions{}, nominal_px_per_um, name);
      if (v.ok()) {
        ViewObservation obs = std::move(v).value();
        obs.pattern.square_um = full.square_um;
        views.push_back(std::move(obs));
      } else {
        f->rejected.push_back(v.status().message());
      }
    }
    return views;
  }

  // MOVE_ABSOLUTE to `pose`, wait DONE, then grab until a frame was scanned
  // at that pose (imaging follows the stage state asynchronously; stage
  // quantisation 1 nm, 1 µrad). A frame without a stage pose (a bridge
  // without feedback) is trusted after DONE.
  Result<Frame> MoveAndGrab(const Pose6& pose, std::chrono::milliseconds move_timeout,
                            std::chrono::milliseconds grab_timeout) {
    msg::StageCommand cmd;
    cmd.kind(msg::STAGE_MOVE_ABSOLUTE);
    cmd.target(dds::ToMsg(pose));
    uint64_t id = 0;
    auto acc = stage_->Call(cmd, move_timeout, &id);
    if (!acc.ok()) return acc.status();
    if (acc->status().code() != msg::REPLY_ACCEPTED && acc->status().code() != msg::REPLY_OK)
      return Refused("stage refused pose " + pose.ToStringDegrees() + ": " + acc->status().message());
    if (acc->phase() != msg::STAGE_REPLY_DONE) {
      auto done = stage_->WaitReply(id, move_timeout);
      if (!done.ok()) return done.status();
      if (done->phase() != msg::STAGE_REPLY_DONE)
        return Failed("stage did not reach pose " + pose.ToStringDegrees() + ": " + done->status().message());
    }
    Result<Frame> frame = Timeout("no frame");
    for (int attempt = 0; attempt < 20 && !cancel_; ++attempt) {
      frame = Grab(grab_timeout);
      if (!frame.ok()) return frame.status();
      if (!frame->stage_pose) break;
      const Vector6d d = frame->stage_pose->AsVector() - pose.AsVector();
      if (d.head<3>().cwiseAbs().maxCoeff() < 0.01 && d.tail<3>().cwiseAbs().maxCoeff() < 1e-5) break;
    }
    return frame;
  }

  HandEyeCaptureOptions HandEyeCapture() const {
    HandEyeCaptureOptions cap;
    cap.xy_move_px = options_.hand_eye_xy_move_px;
    cap.z_move_px = options_.hand_eye_z_move_px;
    return cap;
  }

  // Sim backend: from the hand-eye scene's goal pose, rendered in-process.
  Result<std::vector<HandEyeMove>> HandEyeMovesSim(Finished* f) {
    HandEyeCaptureOptions cap = HandEyeCapture();
    cap.seed = hand_eye_scene_.seed;
    auto c = CaptureHandEyeMoves(*hand_eye_microscope_, hand_eye_scene_.column, hand_eye_scene_.goal_pose, cap);
    if (!c.ok()) return c.status();
    f->rejected = c->rejected;
    f->magnification = hand_eye_scene_.column.magnification;
    return c->moves;
  }

  // Topics backend: the moves are relative to the pose of a first frame; the
  // move is the commanded one (the stage's readback agrees within 1 nm). The
  // stage goes back to the start pose at the end, also after an error.
  Result<std::vector<HandEyeMove>> HandEyeMovesThroughTopics(Finished* f) {
    using std::chrono::milliseconds;
    const milliseconds move_timeout(static_cast<int64_t>(options_.move_timeout_s * 1000));
    const milliseconds grab_timeout(static_cast<int64_t>(options_.grab_timeout_s * 1000));
    auto first = Grab(grab_timeout);
    if (!first.ok()) return first.status();
    if (!first->stage_pose) return Refused("hand-eye: frames carry no stage pose: the moves need a start pose");
    if (!(first->pixel_size_um > 0)) return Refused("hand-eye: frames carry no pixel size: cannot size the moves");
    f->magnification = first->magnification;
    const Pose6 base = *first->stage_pose;
    const cv::Mat base_image = first->image.clone();
    double xy_um = 0, z_um = 0;
    HandEyeMoveLengths(HandEyeCapture(), 1.0 / first->pixel_size_um, &xy_um, &z_um);
    std::vector<HandEyeMove> moves;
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
      auto frame = MoveAndGrab(q, move_timeout, grab_timeout);
      if (!frame.ok()) {
        status = frame.status();
        break;
      }
      const std::string name = "move (" + std::to_string(d.x()) + ", " + std::to_string(d.y()) + ", " +
                               std::to_string(d.z()) + ") um";
      auto reg = RegisterTranslation(base_image, frame->image, HandEyeCapture().registration);
      if (!reg.ok()) {
        f->rejected.push_back(name + ": " + reg.status().message());
        continue;
      }
      moves.push_back({d, reg->shift_px, name});
    }
    auto back = MoveAndGrab(base, move_timeout, grab_timeout);
    if (!status.ok()) return status;
    if (!back.ok()) return Failed("hand-eye: could not return to the start pose: " + back.status().message());
    return moves;
  }

  Result<Frame> Grab(std::chrono::milliseconds timeout) {
    msg::GrabRequest g;
    g.count(1);
    uint64_t id = 0;
    auto rep = grab_->Call(g, timeout, &id);
    if (!rep.ok()) return rep.status();
    if (rep->status().code() != msg::REPLY_OK && rep->status().code() != msg::REPLY_ACCEPTED)
      return Refused("imaging refused the grab: " + rep->status().message());
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    msg::Frame m;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (!frames_->WaitTake(&m, left)) break;
      if (m.request_id() == id) return dds::FromMsg(m);
    }
    return Timeout("no frame for grab request " + std::to_string(id));
  }

  // Dispatcher thread: publish (valid results only), store, reply.
  void Finish(const Finished& f) {
    JoinWorker();
    busy_ = false;
    msg::CalibrationReply rep;
    if (!f.status.ok()) {
      std::string message = f.status.message();
      if (!f.rejected.empty()) message += " (first rejected view: " + f.rejected.front() + ")";
      dds::SetReplyStatus(&rep, f.req.id(), f.status.code() == StatusCode::kInvalidInput ? msg::REPLY_REFUSED
                                                                                         : msg::REPLY_ERROR,
                          message);
      ReportError((f.req.hand_eye() ? "hand-eye calibration failed: " : "calibration failed: ") + message);
      server_->Reply(f.req, rep);
      return;
    }
    if (f.hand_eye) {
      FinishHandEye(f, &rep);
      return;
    }
    const msg::CalibrationResult m = ToMsg(*f.result, f.magnification);
    nlohmann::json j = ToJson(*f.result);
    j["magnification"] = f.magnification;
    j["rejected"] = f.rejected;
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(options_.store).parent_path(), ec);
    const std::string tmp = options_.store + ".tmp";
    {
      std::ofstream out(tmp);
      out << j.dump(2) << "\n";
    }
    std::filesystem::rename(tmp, options_.store, ec);  // atomic: a crash never leaves half a file
    if (ec) ReportError("could not store the calibration in " + options_.store + ": " + ec.message());
    result_->Write(m);
    ReportOk();
    dds::SetReplyStatus(&rep, f.req.id(), msg::REPLY_OK, "");
    rep.result(m);
    server_->Reply(f.req, rep);
    spdlog::info("calibrated: {} px {:.6g} py {:.6g} rms {:.3f} px over {} views", m.model(), m.px(), m.py(),
                 m.rms_px(), f.result->views.size());
  }

  // Dispatcher thread: store, publish (transient local), reply.
  void FinishHandEye(const Finished& f, msg::CalibrationReply* rep) {
    const msg::HandEyeResult m = ToMsg(*f.hand_eye, f.magnification, NominalCameraRStage());
    nlohmann::json j;
    j["hand_eye"] = HandEyeToJson(*f.hand_eye, NominalCameraRStage());
    j["magnification"] = f.magnification;
    j["not_registered"] = f.rejected;
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(options_.hand_eye_store).parent_path(), ec);
    const std::string tmp = options_.hand_eye_store + ".tmp";
    {
      std::ofstream out(tmp);
      out << j.dump(2) << "\n";
    }
    std::filesystem::rename(tmp, options_.hand_eye_store, ec);  // atomic
    if (ec) ReportError("could not store the hand-eye result in " + options_.hand_eye_store + ": " + ec.message());
    hand_eye_->Write(m);
    ReportOk();
    dds::SetReplyStatus(rep, f.req.id(), msg::REPLY_OK, "");
    rep->hand_eye(m);
    server_->Reply(f.req, *rep);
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
  std::unique_ptr<dds::Writer<msg::HandEyeResult>> hand_eye_;
  std::unique_ptr<dds::Writer<msg::CalibrationResult>> result_;
  std::unique_ptr<dds::Client<msg::StageCommand, msg::StageReply>> stage_;
  std::unique_ptr<dds::Client<msg::GrabRequest, msg::ColumnReply>> grab_;
  std::unique_ptr<dds::Reader<msg::Frame>> frames_;
  std::unique_ptr<dds::Server<msg::CalibrationRequest, msg::CalibrationReply>> server_;
  std::thread worker_;
  bool busy_ = false;
  std::atomic<bool> cancel_{false};
};

}  // namespace
}  // namespace semvs::calibration

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "calibration",
                                 "SEM calibration service (thesis ch. 2): drives the stage, grabs, calibrates",
                                 [] { return std::make_unique<semvs::calibration::CalibrationService>(); });
}
