// semvs-dfd: the depth-from-defocus service, a thin DDS adapter around
// semvs::dfd::EstimateFrame (services/dfd/core). Topics and requests:
// docs/dfd.md. Everything runs on the dispatcher thread except the training
// sweep's worker, which talks to the stage and Post()s back.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <sstream>
#include <thread>
#include <type_traits>

#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/dfd/depth_map.h"
#include "semvs/dfd/estimator.h"
#include "semvs/dfd/optics.h"
#include "tools/depth_map_io.h"

namespace semvs::dfd {
namespace {

using StageClient = dds::Client<msg::StageCommand, msg::StageReply>;
using DfdServer = dds::Server<msg::DfdRequest, msg::DfdReply>;

// A depth-map TIFF path: .tif/.tiff in an existing folder (throws InputError otherwise).
void CheckTiffPath(const std::string& path) {
  const std::filesystem::path p(path);
  SEMVS_THROW_UNLESS(p.extension() == ".tif" || p.extension() == ".tiff",
                     "depth map file '" << path << "' must end in .tif or .tiff");
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
  SEMVS_THROW_UNLESS(std::filesystem::is_directory(dir), "depth map folder '" << dir.string() << "' does not exist");
}

struct ServiceOptions {
  std::string function = "tenengrad";
  std::string prefilter = "median3";   // §4.2.3 uses a 3×3 median
  int roi_x = 0, roi_y = 0, roi_width = 0, roi_height = 0;  // 0×0: whole frame
  double aperture_radius_um = 90;
  std::string side = "below";          // one-sided depth (§7.4.2): below | above
  bool particle_filter = true;
  int particles = 200;
  double stage_timeout_s = 30;         // per move of a training sweep
  double frame_timeout_s = 10;         // per captured training frame
  int max_sweep_steps = 400;
  // DFD_DEPTH_MAP (docs/depth-map.md): the TIFF to write (empty: none unless
  // the request names one) and the shape-from-focus options.
  std::string depth_map_file;
  std::string depth_map_function = "tenengrad";
  int depth_map_window_px = 41;
  int depth_map_fit_half_width = 10;
  double depth_map_min_snr = 16;

  DepthMapOptions ToDepthMap() const {
    DepthMapOptions d;
    auto f = ParseSharpnessFunction(depth_map_function);
    SEMVS_THROW_UNLESS(f.ok(), f.status().message());
    d.function = *f;
    auto p = ParsePreFilter(prefilter);
    SEMVS_THROW_UNLESS(p.ok(), p.status().message());
    d.sharpness.prefilter.filter = *p;
    d.window_px = depth_map_window_px;
    d.fit_half_width_frames = depth_map_fit_half_width;
    d.min_snr = depth_map_min_snr;
    std::string why;
    SEMVS_THROW_UNLESS(d.IsValid(&why), "depth map: " << why);
    if (!depth_map_file.empty()) CheckTiffPath(depth_map_file);
    return d;
  }

  EstimatorOptions ToEstimator() const {
    EstimatorOptions e;
    auto f = ParseSharpnessFunction(function);
    SEMVS_THROW_UNLESS(f.ok(), f.status().message());
    e.function = *f;
    auto p = ParsePreFilter(prefilter);
    SEMVS_THROW_UNLESS(p.ok(), p.status().message());
    e.sharpness.prefilter.filter = e.gradient.prefilter.filter = e.fourier.prefilter.filter = *p;
    SEMVS_THROW_UNLESS(roi_x >= 0 && roi_y >= 0 && roi_width >= 0 && roi_height >= 0, "roi must be >= 0");
    e.roi = cv::Rect(roi_x, roi_y, roi_width, roi_height);
    e.aperture_radius_um = aperture_radius_um;
    SEMVS_THROW_UNLESS(side == "below" || side == "above", "side must be 'below' or 'above'");
    e.side = side == "below" ? DefocusSide::kBelowFocus : DefocusSide::kAboveFocus;
    e.use_particle_filter = particle_filter;
    e.particle_filter.num_particles = particles;
    std::string why;
    SEMVS_THROW_UNLESS(e.IsValid(&why), why);
    SEMVS_THROW_UNLESS(stage_timeout_s > 0 && frame_timeout_s > 0, "timeouts must be > 0");
    SEMVS_THROW_UNLESS(max_sweep_steps >= 6, "max_sweep_steps must be >= 6");
    return e;
  }
};

ServiceOptions ReadOptions(const YAML::Node& n) {
  ServiceOptions o;
  RejectUnknownKeys(n, {"function", "prefilter", "roi_x", "roi_y", "roi_width", "roi_height",
                        "aperture_radius_um", "side", "particle_filter", "particles",
                        "stage_timeout_s", "frame_timeout_s", "max_sweep_steps", "depth_map_file",
                        "depth_map_function", "depth_map_window_px", "depth_map_fit_half_width", "depth_map_min_snr"},
                    "dfd config");
  ReadOpt(n, "function", &o.function);
  ReadOpt(n, "prefilter", &o.prefilter);
  ReadOpt(n, "roi_x", &o.roi_x);
  ReadOpt(n, "roi_y", &o.roi_y);
  ReadOpt(n, "roi_width", &o.roi_width);
  ReadOpt(n, "roi_height", &o.roi_height);
  ReadOpt(n, "aperture_radius_um", &o.aperture_radius_um);
  ReadOpt(n, "side", &o.side);
  ReadOpt(n, "particle_filter", &o.particle_filter);
  ReadOpt(n, "particles", &o.particles);
  ReadOpt(n, "stage_timeout_s", &o.stage_timeout_s);
  ReadOpt(n, "frame_timeout_s", &o.frame_timeout_s);
  ReadOpt(n, "max_sweep_steps", &o.max_sweep_steps);
  ReadOpt(n, "depth_map_file", &o.depth_map_file);
  ReadOpt(n, "depth_map_function", &o.depth_map_function);
  ReadOpt(n, "depth_map_window_px", &o.depth_map_window_px);
  ReadOpt(n, "depth_map_fit_half_width", &o.depth_map_fit_half_width);
  ReadOpt(n, "depth_map_min_snr", &o.depth_map_min_snr);
  return o;
}

msg::SharpnessEstimate ToMsg(const EstimatorOutput& out, const Frame& frame) {
  msg::SharpnessEstimate m;
  const FrameEstimate& e = out.estimate;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.header().seq(frame.seq);
  m.frame_seq(frame.seq);
  m.function(e.function);
  m.value(e.sharpness.value);
  m.value_per_pixel(e.sharpness.value_per_pixel);
  m.roi_x(e.sharpness.roi.x);
  m.roi_y(e.sharpness.roi.y);
  m.roi_width(e.sharpness.roi.width);
  m.roi_height(e.sharpness.roi.height);
  m.gradient_g(e.gradient.g);
  m.dg_dz_per_um(e.jacobian_valid ? e.dg_dz_per_um * e.gradient.pixel_count : 0.0);
  m.sigma_valid(e.blur.has_value());
  m.sigma_px(e.blur ? e.blur->sigma_px : 0.0);
  const std::optional<double> z = e.depth_filtered ? std::optional<double>(e.depth_filtered->z_um)
                                  : e.depth_from_gradient ? std::optional<double>(e.depth_from_gradient->z_um)
                                                          : std::nullopt;
  m.depth_valid(z.has_value());
  m.depth_um(z.value_or(0.0));
  m.depth_std_um(e.depth_filtered ? e.depth_filtered->z_std_um : 0.0);
  m.noise_level(e.noise_level);
  if (out.status.ok()) {
    m.status(msg::REPLY_OK);
  } else {
    m.status(out.status.code() == StatusCode::kRefused ? msg::REPLY_REFUSED : msg::REPLY_ERROR);
    m.message(out.status.message());
  }
  return m;
}

// The learned optics into the model message (idl/Dfd.idl, DfdModel).
void OpticsToMsg(const LearnedOptics& o, msg::DfdModel* m) {
  m->optics_valid(true);
  m->sigma_per_um_px(o.slope_px_per_um);
  m->sigma_per_um_std_px(o.slope_std_px_per_um);
  m->depth_of_field_um(o.depth_of_field_um);
  m->depth_of_field_std_um(o.depth_of_field_std_um);
  m->aperture_radius_um(o.aperture_radius_um);
  m->aperture_radius_std_um(o.aperture_radius_std_um);
  m->focus_z_um(o.focus_z_um);
  m->focus_z_std_um(o.focus_z_std_um);
  m->g_peak_offset_um(o.g_peak_offset_um);
  m->g_peak_offset_std_um(o.g_peak_offset_std_um);
  m->start_below_focus(o.SideOf(0) == DefocusSide::kBelowFocus);
  m->side_significance(o.SideSignificance(0));
  m->optics_working_distance_mm(o.working_distance_mm);
  m->optics_pixel_size_um(o.pixel_size_um);
}

// The height map as published on rt/semvs/dfd/depth_map (idl/Dfd.idl).
msg::DepthMap ToMsg(const DepthMap& map, const Frame& first, double start_z_um, const std::string& file,
                    const DepthMapOptions& options) {
  msg::DepthMap m;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.header().seq(first.seq);
  m.frame_seq(first.seq);
  m.width(static_cast<uint32_t>(map.height_um.cols));
  m.height(static_cast<uint32_t>(map.height_um.rows));
  auto copy = [](const cv::Mat& a, auto* out) {
    using T = typename std::remove_reference_t<decltype(*out)>::value_type;
    const cv::Mat c = a.isContinuous() ? a : a.clone();
    out->assign(c.ptr<T>(), c.ptr<T>() + c.total());
  };
  copy(map.height_um, &m.height_um());
  copy(map.confidence, &m.confidence());
  copy(map.mask, &m.mask());
  m.best_focus_z_um(map.best_focus_z_um);
  m.start_z_um(start_z_um);
  m.working_distance_mm(first.working_distance_mm);
  m.pixel_size_um(first.pixel_size_um);
  m.coverage(map.coverage);
  m.frames(static_cast<uint32_t>(map.frames));
  m.function(std::string(ToString(options.function)));
  m.file(file);
  return m;
}

class DfdService : public dds::ManagedService {
 public:
  DfdService() : ManagedService("dfd") {}
  ~DfdService() override { JoinWorker(); }

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    // an InputError becomes InvalidInput in ManagedService::Configure
    options_ = ReadOptions(config);
    estimator_ = options_.ToEstimator();
    depth_options_ = options_.ToDepthMap();
    estimates_ = participant().MakeWriter<msg::SharpnessEstimate>(dds::topics::kDfdEstimate,
                                                                  dds::qos::kImageReliable);
    model_ = participant().MakeWriter<msg::DfdModel>(dds::topics::kDfdModel, dds::qos::kState);
    depth_map_ = participant().MakeWriter<msg::DepthMap>(dds::topics::kDfdDepthMap, dds::qos::kState);
    frames_ = std::make_unique<dds::FrameInput>(
        participant(), dispatcher(), frame_transport(), [this](const dds::FrameRef& f) { OnFrame(f); },
        [this](const std::string& why) { ReportError(why); });
    server_ = std::make_unique<DfdServer>(participant(), dispatcher(), dds::topics::kDfdRequest,
                                          [this](const msg::DfdRequest& r, msg::DfdReply* rep) { OnRequest(r, rep); });
    PublishModel();
    return Status::Ok();
  }
  void OnDeactivate() override { cancel_ = true; }
  void OnShutdown() override {
    cancel_ = true;
    JoinWorker();
    server_.reset();
    stage_.reset();
    model_.reset();
    depth_map_.reset();
    estimates_.reset();
    frames_.reset();
  }

 private:
  // `ref.frame` may view a loaned sample: whatever outlives the call is Keep()-copied.
  void OnFrame(const dds::FrameRef& ref) {
    const auto t0 = std::chrono::steady_clock::now();  // compute_ms: this handler's own processing
    const Frame& frame = ref.frame;
    if (pending_reference_) {
      const msg::DfdRequest req = *pending_reference_;
      pending_reference_.reset();
      auto next = SetReference(frame, state_, estimator_);
      msg::DfdReply rep;
      if (next.ok()) {
        state_ = std::move(next).value();
        rep.status().code(msg::REPLY_OK);
        rep.status().message("reference set from frame " + std::to_string(frame.seq));
      } else {
        rep.status().code(next.status().code() == StatusCode::kRefused ? msg::REPLY_REFUSED : msg::REPLY_ERROR);
        rep.status().message(next.status().message());
      }
      server_->Reply(req, rep);
    }
    EstimatorOutput out = EstimateFrame(frame, state_, estimator_);
    state_ = std::move(out.next);
    msg::SharpnessEstimate estimate = ToMsg(out, frame);
    estimate.compute_ms(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    estimates_->Write(estimate);
    // A frame stamped with the stage's readback must show the stage where the
    // sweep put it: under load the imaging side can scan once more at the old pose.
    const bool at_pose = !capture_expect_z_ || !frame.stage_pose ||
                         std::abs(frame.stage_pose->z_um - *capture_expect_z_) <= capture_tol_um_;
    if (capture_ && frame.seq >= capture_min_seq_ && at_pose) {
      capture_->set_value({ref.Keep(), out.status.ok() ? std::optional<FrameEstimate>(out.estimate) : std::nullopt});
      capture_.reset();
    }
    last_seq_ = frame.seq;
    last_stage_z_ = frame.stage_pose ? std::optional<double>(frame.stage_pose->z_um) : std::nullopt;
  }

  void OnRequest(const msg::DfdRequest& req, msg::DfdReply* rep) {
    switch (req.kind()) {
      case msg::DFD_SET_REFERENCE:
        SEMVS_THROW_UNLESS(!pending_reference_, "a reference request is already waiting for a frame");
        pending_reference_ = req;
        rep->status().code(msg::REPLY_ACCEPTED);
        rep->status().message("the next frame becomes the reference");
        return;
      case msg::DFD_SET_FUNCTION: {
        auto f = ParseSharpnessFunction(req.function());
        SEMVS_THROW_UNLESS(f.ok(), f.status().message());
        estimator_.function = *f;
        rep->status().message("function " + req.function());
        return;
      }
      case msg::DFD_RESET:
        SEMVS_THROW_UNLESS(!training_, "a training sweep is running");
        state_ = EstimatorState{};
        PublishModel();
        return;
      case msg::DFD_TRAIN_SWEEP:
      case msg::DFD_DEPTH_MAP:
        StartSweep(req, rep);
        return;
    }
    SEMVS_THROW_UNLESS(false, "unknown request kind");
  }

  // DFD_TRAIN_SWEEP and DFD_DEPTH_MAP: move the stage relatively to z_from,
  // then by z_step up to z_to, take the first frame scanned at each commanded
  // z, move back to the start; then fit the models (TrainDepthModel) or
  // estimate the height map (EstimateDepthMap). z is relative to the pose at
  // the start of the sweep.
  void StartSweep(const msg::DfdRequest& req, msg::DfdReply* rep) {
    SEMVS_THROW_UNLESS(!training_, "a sweep is already running");
    SEMVS_THROW_UNLESS(std::isfinite(req.z_from_um()) && std::isfinite(req.z_to_um()) && req.z_step_um() > 0,
                       "sweep needs finite z_from_um/z_to_um and z_step_um > 0");
    SEMVS_THROW_UNLESS(req.z_to_um() > req.z_from_um(), "z_to_um must be > z_from_um");
    const int steps = static_cast<int>(std::floor((req.z_to_um() - req.z_from_um()) / req.z_step_um() + 1e-9)) + 1;
    const bool depth_map = req.kind() == msg::DFD_DEPTH_MAP;
    const int max_steps = depth_map ? std::min(256, options_.max_sweep_steps) : options_.max_sweep_steps;
    SEMVS_THROW_UNLESS(steps >= 6 && steps <= max_steps, "sweep has " << steps << " steps; allowed 6.." << max_steps);
    if (depth_map && !req.output_file().empty()) CheckTiffPath(req.output_file());
    SEMVS_THROW_UNLESS(!depth_map || last_stage_z_.has_value(),
                       "no frame with a stage pose seen yet: a depth map needs frames stamped with the stage z");
    if (!stage_) stage_ = std::make_unique<StageClient>(participant(), dds::topics::kStageCommand);
    JoinWorker();
    training_ = true;
    cancel_ = false;
    rep->status().code(msg::REPLY_ACCEPTED);
    rep->status().message(std::string(depth_map ? "depth-map" : "training") + " sweep of " + std::to_string(steps) +
                          " steps started");
    sweep_start_z_ = last_stage_z_;
    capture_tol_um_ = std::max(0.5, 0.25 * req.z_step_um());
    worker_ = std::thread([this, req, steps, depth_map] {
      if (depth_map) {
        RunDepthMap(req, steps);
      } else {
        RunTraining(req, steps);
      }
    });
  }

  struct Captured {
    Frame frame;
    std::optional<FrameEstimate> estimate;
  };

  // Worker thread: one relative z move, waited for until done.
  Status MoveZ(double dz) {
    const auto stage_timeout = std::chrono::milliseconds(static_cast<int>(options_.stage_timeout_s * 1000));
    msg::StageCommand c;
    c.kind(msg::STAGE_MOVE_RELATIVE);
    Pose6 d;
    d.z_um = dz;
    c.target(dds::ToMsg(d));
    uint64_t id = 0;
    auto first = stage_->Call(c, stage_timeout, &id);
    if (!first.ok()) return first.status();
    if (first->phase() == msg::STAGE_REPLY_REFUSED) return Refused("stage refused: " + first->status().message());
    if (first->phase() == msg::STAGE_REPLY_DONE) return Status::Ok();
    auto done = stage_->WaitReply(id, stage_timeout);
    if (!done.ok()) return done.status();
    if (done->phase() != msg::STAGE_REPLY_DONE) return Failed("stage move aborted: " + done->status().message());
    return Status::Ok();
  }

  // Worker thread: the next frame scanned at offset_um (frames are captured on the dispatcher).
  Result<Captured> CaptureAt(double offset_um) {
    const auto frame_timeout = std::chrono::milliseconds(static_cast<int>(options_.frame_timeout_s * 1000));
    auto p = std::make_shared<std::promise<Captured>>();
    std::future<Captured> fut = p->get_future();
    dispatcher().Post([this, p, offset_um] {
      capture_ = p;
      capture_min_seq_ = last_seq_ + 2;  // skip a frame scanned during the move
      capture_expect_z_ = sweep_start_z_ ? std::optional<double>(*sweep_start_z_ + offset_um) : std::nullopt;
    });
    if (fut.wait_for(frame_timeout) != std::future_status::ready) {
      dispatcher().Post([this] { capture_.reset(); });
      return Timeout("no frame within " + std::to_string(options_.frame_timeout_s) + " s");
    }
    return fut.get();
  }

  struct SweepResult {
    Status status;  // of the sweep itself
    Status back;    // of the move back to the start
  };

  // Worker thread: the sweep of StartSweep; on_frame(z offset, frame) for each
  // captured frame. The stage returns to the start on every path.
  SweepResult DriveSweep(const msg::DfdRequest& req, int steps,
                         const std::function<void(double, Captured&&)>& on_frame) {
    Status status = Status::Ok();
    double at = 0;  // current offset from the start pose
    for (int i = 0; i < steps && status.ok() && !cancel_; ++i) {
      const double z = req.z_from_um() + i * req.z_step_um();
      status = MoveZ(z - at);
      if (!status.ok()) break;
      at = z;
      auto c = CaptureAt(at);
      if (!c.ok()) {
        status = c.status();
        break;
      }
      on_frame(z, std::move(c).value());
    }
    if (cancel_ && status.ok()) status = Cancelled("sweep cancelled");
    return {status, at != 0 ? MoveZ(-at) : Status::Ok()};
  }

  // DFD_TRAIN_SWEEP: the depth models (TrainDepthModel) and the optics
  // (LearnOpticsFromSweep: slope, DoF, aperture, side of focus, G-peak offset)
  // from the same frames. The optics are published only when they could be
  // learned; a sweep that does not cross focus leaves the previous optics.
  void RunTraining(msg::DfdRequest req, int steps) {
    std::vector<TrainingSample> samples;
    std::vector<SweepImage> images;
    Frame first;
    const SweepResult run = DriveSweep(req, steps, [&](double z, Captured&& c) {
      if (images.empty()) first = c.frame;
      images.push_back({z, c.frame.image});
      if (!c.estimate) return;  // texture-less at this depth: no sample
      TrainingSample t;
      t.z_um = z;
      t.g = c.estimate->gradient.g_per_pixel;
      t.sigma_valid = c.estimate->blur.has_value();
      if (t.sigma_valid) t.sigma_px = c.estimate->blur->sigma_px;
      samples.push_back(t);
    });
    const Status back = run.back;
    Result<DepthModel> model = run.status.ok()
                                   ? TrainDepthModel(samples, DepthTrainingOptions{.side = estimator_.side})
                                   : Result<DepthModel>(run.status);
    Result<LearnedOptics> optics =
        run.status.ok() ? LearnOpticsFromSweep(images, first.working_distance_mm, first.pixel_size_um)
                        : Result<LearnedOptics>(run.status);
    images.clear();
    dispatcher().Post([this, req, model, optics, back] {
      msg::DfdReply rep;
      if (optics.ok()) {
        optics_ = *optics;
        // The analytic Jacobian's ∂σ²/∂Z uses the learned aperture from now on.
        estimator_.aperture_radius_um = optics->aperture_radius_um;
      }
      const std::string optics_note =
          optics.ok() ? "; optics: D " + std::to_string(optics->depth_of_field_um) + " um, aperture " +
                            std::to_string(optics->aperture_radius_um) + " +- " +
                            std::to_string(optics->aperture_radius_std_um) + " um"
                      : "; optics not learned: " + optics.status().message();
      if (model.ok()) {
        auto next = SetModel(*model, state_, estimator_);
        if (next.ok()) {
          state_ = std::move(next).value();
          PublishModel();
          rep.status().code(msg::REPLY_OK);
          rep.status().message("trained: best focus at " + std::to_string(model->best_focus_z_um) + " um" +
                               optics_note +
                               (back.ok() ? "" : "; returning to the start failed: " + back.message()));
        } else {
          rep.status().code(msg::REPLY_ERROR);
          rep.status().message(next.status().message());
        }
      } else {
        if (optics.ok()) PublishModel();
        rep.status().code(model.status().code() == StatusCode::kRefused ? msg::REPLY_REFUSED : msg::REPLY_ERROR);
        rep.status().message("training failed: " + model.status().message() + optics_note);
        ReportError(rep.status().message());
      }
      server_->Reply(req, rep);
      training_ = false;
    });
  }

  // DFD_DEPTH_MAP: the frames at each commanded offset → EstimateDepthMap →
  // the TIFF (when a file is configured or requested) → the topic and the reply.
  void RunDepthMap(msg::DfdRequest req, int steps) {
    std::vector<FocusSweepFrame> sweep;
    Frame first;
    const SweepResult run = DriveSweep(req, steps, [&](double z, Captured&& c) {
      if (sweep.empty()) first = c.frame;
      sweep.push_back({z, c.frame.image});
    });
    Result<DepthMap> map = run.status.ok() ? EstimateDepthMap(sweep, depth_options_) : Result<DepthMap>(run.status);
    const std::string file = req.output_file().empty() ? options_.depth_map_file : req.output_file();
    Status saved = map.ok() && !file.empty() ? tools::SaveDepthMapTiff(*map, file) : Status::Ok();
    const double start_z = sweep_start_z_.value_or(0.0);
    dispatcher().Post([this, req, map, saved, file, first, start_z, back = run.back] {
      msg::DfdReply rep;
      if (map.ok()) {
        depth_map_->Write(ToMsg(*map, first, start_z, saved.ok() ? file : std::string(), depth_options_));
        rep.status().code(saved.ok() && back.ok() ? msg::REPLY_OK : msg::REPLY_ERROR);
        std::ostringstream m;
        m << "depth map of " << map->frames << " frames: coverage " << map->coverage << ", best focus at "
          << map->best_focus_z_um << " um" << (saved.ok() && !file.empty() ? "; saved " + file : "")
          << (saved.ok() ? "" : "; " + saved.message())
          << (back.ok() ? "" : "; returning to the start failed: " + back.message());
        rep.status().message(m.str());
      } else {
        rep.status().code(map.status().code() == StatusCode::kRefused ? msg::REPLY_REFUSED : msg::REPLY_ERROR);
        rep.status().message("depth map failed: " + map.status().message() +
                             (back.ok() ? "" : "; returning to the start failed: " + back.message()));
      }
      if (!back.ok()) ReportError(rep.status().message());
      server_->Reply(req, rep);
      training_ = false;
    });
  }

  void PublishModel() {
    msg::DfdModel m;
    m.header().stamp(dds::NowTime());
    m.header().frame_id("sem_camera");
    m.trained(state_.model.has_value());
    if (state_.model) {
      m.best_focus_z_um(state_.model->best_focus_z_um);
      m.g_coeffs(state_.model->g_model.Serialize());
      if (state_.model->sigma_model) m.sigma_coeffs(state_.model->sigma_model->Serialize());
    }
    if (optics_) OpticsToMsg(*optics_, &m);
    model_->Write(m);
  }

  void JoinWorker() {
    if (worker_.joinable()) worker_.join();
  }

  ServiceOptions options_;
  EstimatorOptions estimator_;
  DepthMapOptions depth_options_;
  EstimatorState state_;
  std::optional<LearnedOptics> optics_;  // from the last sweep that crossed focus
  std::optional<msg::DfdRequest> pending_reference_;
  std::shared_ptr<std::promise<Captured>> capture_;
  uint64_t capture_min_seq_ = 0, last_seq_ = 0;
  std::optional<double> last_stage_z_, sweep_start_z_, capture_expect_z_;  // stage readback on frames
  double capture_tol_um_ = 0.5;
  std::atomic<bool> training_{false}, cancel_{false};
  std::thread worker_;
  std::unique_ptr<dds::FrameInput> frames_;
  std::unique_ptr<dds::Writer<msg::SharpnessEstimate>> estimates_;
  std::unique_ptr<dds::Writer<msg::DfdModel>> model_;
  std::unique_ptr<dds::Writer<msg::DepthMap>> depth_map_;
  std::unique_ptr<DfdServer> server_;
  std::unique_ptr<StageClient> stage_;
};

}  // namespace
}  // namespace semvs::dfd

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "dfd", "depth-from-defocus estimator",
                                 [] { return std::make_unique<semvs::dfd::DfdService>(); });
}
