// semvs-dfd: the depth-from-defocus service, a thin DDS adapter around
// semvs::dfd::EstimateFrame (services/dfd/core). Topics and requests:
// docs/dfd.md. Everything runs on the dispatcher thread except the training
// sweep's worker, which talks to the stage and Post()s back.
#include <chrono>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <thread>

#include "semvs/common/log.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/dds/writer_binding.h"
#include "semvs/dfd/depth_map.h"
#include "semvs/dfd/estimator.h"
#include "semvs/dfd/optics.h"
#include "depth_map_request.h"
#include "dfd_msg.h"
#include "dfd_options.h"
#include "sweep_io.h"

namespace semvs::dfd {
namespace {

using DfdServer = dds::Server<msg::DfdRequest, msg::DfdReply>;

class DfdService : public dds::ManagedService {
 public:
  DfdService() : ManagedService("dfd") {}
  ~DfdService() override { JoinWorker(); }

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    // an InputError becomes InvalidInput in ManagedService::Configure
    options_ = ServiceOptionTable().Parse(config);
    estimator_ = options_.ToEstimator();
    depth_options_ = options_.ToDepthMap();
    dds_ = std::make_unique<DdsEntities>();
    // The sweep's port first: OnFrame hands it every frame.
    dds_->sweep = std::make_unique<SweepIo>(participant(), dispatcher(), options_.stage_timeout_s, options_.frame_timeout_s);
    dds_->estimates =
        participant().MakeWriter<msg::SharpnessEstimate>(dds::topics::kDfdEstimate, dds::qos::kImageReliable);
    dds_->model = participant().MakeWriter<msg::DfdModel>(dds::topics::kDfdModel, dds::qos::kState);
    dds_->depth_map = participant().MakeWriter<msg::DepthMap>(dds::topics::kDfdDepthMap, dds::qos::kState);
    dds_->frames = std::make_unique<dds::FrameInput>(
        participant(), dispatcher(), frame_transport(), [this](const dds::FrameRef& f) { OnFrame(f); },
        [this](const std::string& why) { ReportBadFrame(why); });
    // Frames only from imaging's process (writer_binding.h); lenient until
    // imaging's health is seen, so a test peer without health still feeds it.
    dds_->health = std::make_unique<dds::HealthMonitor>(participant());
    dds_->imaging = std::make_unique<dds::WriterBinding>(*dds_->health, "imaging", "imaging frames", false);
    dds_->frames->TrustOnly(dds_->imaging.get());
    dds_->server = std::make_unique<DfdServer>(
        participant(), dispatcher(), dds::topics::kDfdRequest,
        [this](const msg::DfdRequest& r, msg::DfdReply* rep) { OnRequest(r, rep); });
    PublishModel();
    return Status::Ok();
  }
  void OnDeactivate() override { cancel_ = true; }
  void OnShutdown() override {
    cancel_ = true;
    JoinWorker();
    dds_.reset();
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
      dds_->server->Reply(req, rep);
    }
    EstimatorOutput out = EstimateFrame(frame, state_, estimator_);
    state_ = std::move(out.next);
    msg::SharpnessEstimate estimate = ToMsg(out, frame);
    estimate.compute_ms(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    dds_->estimates->Write(estimate);
    dds_->sweep->OnFrame(ref, out);  // a sweep waiting for this frame takes it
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
        auto f = FromMsg(req.function());
        SEMVS_THROW_UNLESS(f.ok(), f.status().message());
        estimator_.function = *f;
        rep->status().message("function " + std::string(ToString(*f)));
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
    SEMVS_THROW_UNLESS(!depth_map || dds_->sweep->last_stage_z().has_value(),
                       "no frame with a stage pose seen yet: a depth map needs frames stamped with the stage z");
    JoinWorker();
    training_ = true;
    cancel_ = false;
    rep->status().code(msg::REPLY_ACCEPTED);
    rep->status().message(std::string(depth_map ? "depth-map" : "training") + " sweep of " + std::to_string(steps) +
                          " steps started");
    dds_->sweep->Begin(req.z_step_um());
    const SweepPlan plan{req.z_from_um(), req.z_step_um(), steps};
    worker_ = std::thread([this, req, plan, depth_map] {
      if (depth_map) {
        RunDepthMap(req, plan);
      } else {
        RunTraining(req, plan);
      }
    });
  }

  // DFD_TRAIN_SWEEP: the depth models (TrainDepthModel) and the optics
  // (LearnOpticsFromSweep: slope, DoF, aperture, side of focus, G-peak offset)
  // from the same frames. The optics are published only when they could be
  // learned; a sweep that does not cross focus leaves the previous optics.
  void RunTraining(msg::DfdRequest req, SweepPlan plan) {
    std::vector<TrainingSample> samples;
    std::vector<SweepImage> images;
    Frame first;
    const SweepResult run = dds_->sweep->Drive(plan, cancel_, [&](double z, Captured&& c) {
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
      }
      ReportTrainingHealth(rep, back, optics.ok());
      dds_->server->Reply(req, rep);
      training_ = false;
    });
  }

  // A training sweep that failed to train or to learn the optics degrades the
  // health with the reason (the service still estimates every frame:
  // HEALTH_ERROR would make a supervisor drop it as a required service); a
  // stage not back at the start is an error; the next sweep that trains and
  // learns the optics clears the degradation.
  void ReportTrainingHealth(const msg::DfdReply& rep, const Status& back, bool optics_learned) {
    if (!back.ok()) {
      ReportError("training sweep: returning to the start failed: " + back.message());
      training_degraded_ = false;
    } else if (rep.status().code() != msg::REPLY_OK || !optics_learned) {
      ReportDegraded(rep.status().message());
      training_degraded_ = true;
    } else if (training_degraded_) {
      ReportOk(rep.status().message());
      training_degraded_ = false;
    }
  }

  // DFD_DEPTH_MAP (depth_map_request.h); the map is published and the request answered on the dispatcher.
  void RunDepthMap(msg::DfdRequest req, SweepPlan plan) {
    const std::string file = req.output_file().empty() ? options_.depth_map_file : req.output_file();
    DepthMapOutcome out = RunDepthMapSweep(*dds_->sweep, plan, cancel_, depth_options_, file);
    dispatcher().Post([this, req, out = std::move(out)] {
      if (out.map) dds_->depth_map->Write(*out.map);
      if (out.stage_not_back) ReportError(out.reply.status().message());
      dds_->server->Reply(req, out.reply);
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
    dds_->model->Write(m);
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
  std::atomic<bool> training_{false}, cancel_{false};
  bool training_degraded_ = false;  // the health says the last training sweep failed (dispatcher thread)
  std::thread worker_;
  // Every DDS entity of the adapter, made in OnConfigure, dropped at once in
  // OnShutdown in reverse order (the server and the frames first, the sweep's
  // port, which OnFrame uses, last).
  struct DdsEntities {
    // Declared first, destroyed last: the frame input consults the binding.
    std::unique_ptr<dds::HealthMonitor> health;
    std::unique_ptr<dds::WriterBinding> imaging;
    std::unique_ptr<SweepIo> sweep;
    std::unique_ptr<dds::Writer<msg::SharpnessEstimate>> estimates;
    std::unique_ptr<dds::Writer<msg::DepthMap>> depth_map;
    std::unique_ptr<dds::Writer<msg::DfdModel>> model;
    std::unique_ptr<dds::FrameInput> frames;
    std::unique_ptr<DfdServer> server;
  };
  std::unique_ptr<DdsEntities> dds_;
};

}  // namespace
}  // namespace semvs::dfd

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "dfd", "depth-from-defocus estimator",
                                 [] { return std::make_unique<semvs::dfd::DfdService>(); },
                                 semvs::dfd::ServiceOptionTable().Help());
}
