// semvs-autofocus: the DDS adapter around the autofocus core.
//
// Serves rt/semvs/autofocus/request (AutofocusRequest → AutofocusReply):
//   - a run request is answered REPLY_ACCEPTED at once, then a final reply:
//     OK (converged, or "not-converged: ..." with the column at the best WD
//     seen and a confidence <= 0.5), REFUSED (bad request, busy, texture-less
//     or saturated scene: column unchanged), CANCELLED, ERROR (imaging failed);
//   - cancel = true cancels the run in progress (the run replies CANCELLED
//     with the column at the best WD seen; the cancel request gets OK).
// Publishes AutofocusProgress on rt/semvs/autofocus/progress after every frame.
// Drives the imaging service only through its topics: ColumnCommand
// (COLUMN_SET_WORKING_DISTANCE, mm) on rt/semvs/imaging/command, GrabRequest
// on rt/semvs/imaging/grab, frames (request_id = the grab's id) on
// rt/semvs/imaging/frame.
//
// Depth of field (no scenario optics are given to this service): the
// configured depth_of_field_um when > 0 (a lab measurement), else the optics
// the dfd service learned (rt/semvs/dfd/model, aperture scaled to this W and
// pixel size), else the service learns D and the lens hysteresis from its own
// WD sweep (optics_sweep.h) on the first run and keeps them. The scene checks
// run on the first frame before any sweep, so a refusal leaves the column as
// it was. The reply's message says where D came from.
//
// The run loop blocks on imaging, so it runs on a worker thread; replies are
// posted back to the dispatcher thread.
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include "Autofocus.h"
#include "AutofocusPubSubTypes.h"
#include "Dfd.h"
#include "DfdPubSubTypes.h"
#include "Imaging.h"
#include "ImagingPubSubTypes.h"
#include "autofocus_options.h"
#include "semvs/autofocus/autofocus.h"
#include "semvs/autofocus/optics_sweep.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"

namespace semvs::autofocus {
namespace {

using Ms = std::chrono::milliseconds;
using AfServer = dds::Server<msg::AutofocusRequest, msg::AutofocusReply>;

class AutofocusService : public dds::ManagedService {
 public:
  AutofocusService() : ManagedService("autofocus") {}
  ~AutofocusService() override { JoinWorker(); }

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    opt_ = ServiceOptionTable().Parse(config);  // an InputError becomes InvalidInput in Configure

    progress_ = participant().MakeWriter<msg::AutofocusProgress>(dds::topics::kAutofocusProgress,
                                                                 dds::qos::kCommand);
    frames_ = participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    column_state_ = participant().MakeReader<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
    dfd_model_ = participant().MakeReader<msg::DfdModel>(dds::topics::kDfdModel, dds::qos::kState);
    column_ = std::make_unique<dds::Client<msg::ColumnCommand, msg::ColumnReply>>(
        participant(), dds::topics::kImagingCommand);
    grab_ = std::make_unique<dds::Client<msg::GrabRequest, msg::ColumnReply>>(
        participant(), dds::topics::kImagingGrab);
    server_ = std::make_unique<AfServer>(
        participant(), dispatcher(), dds::topics::kAutofocusRequest,
        [this](const msg::AutofocusRequest& req, msg::AutofocusReply* rep) { Handle(req, rep); });
    return Status::Ok();
  }

  void OnDeactivate() override {
    cancel_ = true;  // the run ends at the best WD seen
    JoinWorker();
  }

  void OnShutdown() override {
    cancel_ = true;
    JoinWorker();
    server_.reset();
    grab_.reset();
    column_.reset();
    frames_.reset();
    column_state_.reset();
    dfd_model_.reset();
    progress_.reset();
  }

 private:
  void JoinWorker() {
    if (worker_.joinable()) worker_.join();
  }

  // On the dispatcher thread.
  void Handle(const msg::AutofocusRequest& req, msg::AutofocusReply* rep) {
    if (req.cancel()) {
      SEMVS_THROW_UNLESS(running_, "no autofocus run in progress to cancel");
      cancel_ = true;
      rep->status().message("cancel requested for run " + std::to_string(run_id_));
      return;
    }
    SEMVS_THROW_UNLESS(!running_, "busy: autofocus run " << run_id_ << " in progress");
    // Validate what can be validated before touching the column.
    const std::string method_name = req.method().empty() ? opt_.method : req.method();
    auto method = ParseMethod(method_name);
    SEMVS_THROW_UNLESS(method.ok(), method.status().message());
    MeasureOptions measure;
    auto sharpness = MakeSharpness(req.function(), measure);
    SEMVS_THROW_UNLESS(sharpness.ok(), sharpness.status().message());
    SEMVS_THROW_UNLESS(*method != Method::kClosedLoop || req.function().empty() ||
                           req.function() == "gradient" || req.function() == "G",
                       "closed-loop runs on the image gradient G (eq. 6.3); function '"
                           << req.function() << "' is for the search-based methods");
    const bool has_range = req.wd_min_mm() != 0 || req.wd_max_mm() != 0;
    SEMVS_THROW_UNLESS(!has_range || (std::isfinite(req.wd_min_mm()) && std::isfinite(req.wd_max_mm()) &&
                                      req.wd_min_mm() > 0 && req.wd_max_mm() > req.wd_min_mm()),
                       "working-distance range must satisfy 0 < wd_min_mm < wd_max_mm (got "
                           << req.wd_min_mm() << ", " << req.wd_max_mm() << ")");
    JoinWorker();  // the previous run's thread has finished (running_ is false)
    running_ = true;
    cancel_ = false;
    run_id_ = req.id().request_id();
    rep->status().code(msg::REPLY_ACCEPTED);
    rep->status().message(std::string("accepted: ") + std::string(ToString(*method)));
    worker_ = std::thread([this, req, m = *method, fn = std::move(sharpness).value()] {
      msg::AutofocusReply final_rep = Run(req, m, fn);
      dispatcher().Post([this, req, final_rep] {
        server_->Reply(req, final_rep);
        running_ = false;
      });
    });
  }

  // Sets the column's working distance; false (and *why) on failure.
  bool SetWd(double wd_mm, std::string* why) {
    msg::ColumnCommand cmd;
    cmd.kind(msg::COLUMN_SET_WORKING_DISTANCE);
    cmd.value(wd_mm);
    auto r = column_->Call(cmd, Ms(opt_.command_timeout_ms));
    if (!r.ok()) {
      *why = "imaging refused/failed WD " + std::to_string(wd_mm) + " mm: " + r.status().message();
      return false;
    }
    return true;
  }

  // Grabs one frame (the frame carrying the grab's request id).
  Result<Frame> Grab() {
    msg::GrabRequest g;
    g.count(1);
    const uint64_t id = grab_->Send(&g, Ms(opt_.command_timeout_ms));
    if (id == 0) return Timeout("no imaging grab server within " + std::to_string(opt_.command_timeout_ms) + " ms");
    const auto deadline = dds::Clock::now() + Ms(opt_.frame_timeout_ms);
    msg::Frame m;
    while (dds::Clock::now() < deadline) {
      auto err = grab_->WaitReply(id, Ms(0));
      if (!err.ok() && err.status().code() != StatusCode::kTimeout)
        return Failed("imaging grab failed: " + err.status().message());
      if (frames_->WaitTake(&m, Ms(50)) && m.request_id() == id) return dds::FromMsg(m);
    }
    return Timeout("no frame from imaging within " + std::to_string(opt_.frame_timeout_ms) + " ms");
  }

  void PublishProgress(uint64_t request_id, const State& s) {
    msg::AutofocusProgress p;
    p.header().stamp(dds::NowTime());
    p.header().frame_id("autofocus");
    p.header().seq(++progress_seq_);
    p.request_id(request_id);
    p.images(static_cast<uint32_t>(s.images));
    if (!s.samples.empty()) {
      p.working_distance_mm(s.samples.back().wd_mm);
      p.g(s.samples.back().g);
    }
    p.epsilon(s.epsilon);
    progress_->Write(p);
  }

  // D (and the hysteresis when learned here) into *o; the returned text says
  // where they came from. Runs the own WD sweep when nothing else is known.
  Result<std::string> DepthOfField(const Frame& f0, double column_wd_mm, Options& o) {
    o.hysteresis_um = opt_.hysteresis_um;
    if (opt_.depth_of_field_um > 0) {
      o.depth_of_field_um = opt_.depth_of_field_um;
      return std::string("D configured (") + std::to_string(o.depth_of_field_um) + " um)";
    }
    msg::DfdModel m;
    while (dfd_model_->WaitTake(&m, Ms(0)))
      if (m.optics_valid()) dfd_optics_ = m;
    if (dfd_optics_) {
      // eq. 1.2: D = 2 s W / R_a with the learned R_a.
      o.depth_of_field_um = 2.0 * f0.pixel_size_um * column_wd_mm * 1e3 / dfd_optics_->aperture_radius_um();
      return "D " + std::to_string(o.depth_of_field_um) + " um from the dfd model's learned aperture " +
             std::to_string(dfd_optics_->aperture_radius_um()) + " um";
    }
    if (!learned_) {
      WdSweepOptions so;
      so.frames_per_pass = opt_.learn_frames_per_pass;
      std::string why;
      auto l = LearnDepthOfFieldByWdSweep(
          [&](double wd_mm) -> Result<Frame> {
            if (cancel_) return Cancelled("cancelled while learning the depth of field");
            if (!SetWd(wd_mm, &why)) return Failed(why);
            return Grab();
          },
          o.wd_min_mm, o.wd_max_mm, so);
      if (!l.ok()) return l.status();
      learned_ = *l;
    }
    o.depth_of_field_um = learned_->DepthOfFieldUmAt(column_wd_mm, f0.pixel_size_um);
    if (opt_.hysteresis_um <= 0) o.hysteresis_um = learned_->hysteresis_um;
    return "D " + std::to_string(o.depth_of_field_um) + " um, hysteresis " + std::to_string(o.hysteresis_um) +
           " um learned by the own WD sweep (" + std::to_string(learned_->frames) + " frames)";
  }

  // On the worker thread: the whole run, returning the final reply.
  msg::AutofocusReply Run(const msg::AutofocusRequest& req, Method method, SharpnessFn sharpness) {
    const auto t0 = dds::Clock::now();
    msg::AutofocusReply rep;
    const auto finish = [&](msg::ReplyCode code, const std::string& message, const State* s) {
      rep.status().code(code);
      rep.status().message(message);
      if (s) {
        rep.working_distance_mm(s->result_command_mm);
        rep.images(static_cast<uint32_t>(s->images));
        rep.confidence(s->confidence);
      }
      rep.time_s(std::chrono::duration<double>(dds::Clock::now() - t0).count());
      return rep;
    };
    // First frame: where the column is and at what pixel size.
    Result<Frame> first = Grab();
    if (!first.ok()) return finish(msg::REPLY_ERROR, first.status().message(), nullptr);
    const Frame& f0 = first.value();
    // The commanded WD from the column state (transient local): a frame's
    // metadata may report the effective focus, which differs by the lens
    // hysteresis. Falls back to the frame's WD when no state is published.
    {
      msg::ColumnState cs;
      bool have = column_state_->WaitTake(&cs, Ms(last_column_wd_mm_ > 0 ? 0 : 200));
      while (have) {
        last_column_wd_mm_ = cs.working_distance_mm();
        have = column_state_->WaitTake(&cs, Ms(0));
      }
    }
    const double column_wd_mm = last_column_wd_mm_ > 0 ? last_column_wd_mm_ : f0.working_distance_mm;
    Options o;
    o.method = method;
    o.max_images = opt_.max_images;
    o.hysteresis_um = opt_.hysteresis_um;
    if (req.wd_min_mm() != 0 || req.wd_max_mm() != 0) {
      o.wd_min_mm = req.wd_min_mm();
      o.wd_max_mm = req.wd_max_mm();
    } else {
      o.wd_min_mm = std::max(0.1, column_wd_mm - opt_.default_range_mm);
      o.wd_max_mm = column_wd_mm + opt_.default_range_mm;
    }
    o.roi = cv::Rect(static_cast<int>(req.roi_x()), static_cast<int>(req.roi_y()),
                     static_cast<int>(req.roi_width()), static_cast<int>(req.roi_height()));
    // Scene checks on the first frame before any WD command (a provisional D
    // of a tenth of the range: the checks do not depend on it).
    {
      Options probe = o;
      probe.depth_of_field_um = (o.wd_max_mm - o.wd_min_mm) * 100.0;
      auto check = Autofocus::Create(probe, sharpness);
      if (!check.ok()) return finish(msg::REPLY_REFUSED, check.status().message(), nullptr);
      const StepOutput first_step = check->Step(f0, check->Start(column_wd_mm).state);
      if (first_step.state.outcome == Outcome::kRefused)
        return finish(msg::REPLY_REFUSED, first_step.state.message, &first_step.state);
    }
    Result<std::string> source = DepthOfField(f0, column_wd_mm, o);
    if (!source.ok()) {
      SetWd(column_wd_mm, &why_unused_);  // back where the run found the column
      const bool cancelled = source.status().code() == StatusCode::kCancelled;
      return finish(cancelled ? msg::REPLY_CANCELLED : msg::REPLY_ERROR, source.status().message(), nullptr);
    }
    auto af = Autofocus::Create(o, sharpness);
    if (!af.ok()) return finish(msg::REPLY_REFUSED, af.status().message(), nullptr);

    StepOutput out = af->Start(column_wd_mm);
    out = af->Step(f0, out.state);
    PublishProgress(req.id().request_id(), out.state);
    std::string why;
    while (out.command.kind == Command::kAcquire) {
      if (cancel_) {
        out = af->Cancel(out.state);
        break;
      }
      bool ok = true;
      for (double wd : out.command.wd_mm) ok = ok && SetWd(wd, &why);
      Result<Frame> f = ok ? Grab() : Result<Frame>(Failed(why));
      if (!f.ok()) {
        // Imaging failed mid-run: try to leave the column at the best WD seen.
        const StepOutput end = af->Cancel(out.state);
        for (double wd : end.command.wd_mm) SetWd(wd, &why);
        return finish(msg::REPLY_ERROR, f.status().message(), &end.state);
      }
      out = af->Step(f.value(), out.state);
      PublishProgress(req.id().request_id(), out.state);
    }
    for (double wd : out.command.wd_mm)
      if (!SetWd(wd, &why)) return finish(msg::REPLY_ERROR, why, &out.state);
    State s = out.state;
    s.message = *source + "; " + s.message;
    switch (s.outcome) {
      case Outcome::kConverged: return finish(msg::REPLY_OK, s.message, &s);
      case Outcome::kNotConverged: return finish(msg::REPLY_OK, "not-converged: " + s.message, &s);
      case Outcome::kRefused: return finish(msg::REPLY_REFUSED, s.message, &s);
      case Outcome::kCancelled: return finish(msg::REPLY_CANCELLED, s.message, &s);
      default: return finish(msg::REPLY_ERROR, s.message, &s);
    }
  }

  ServiceOptions opt_;
  std::unique_ptr<dds::Writer<msg::AutofocusProgress>> progress_;
  std::unique_ptr<dds::Reader<msg::Frame>> frames_;
  std::unique_ptr<dds::Reader<msg::ColumnState>> column_state_;
  std::unique_ptr<dds::Client<msg::ColumnCommand, msg::ColumnReply>> column_;
  std::unique_ptr<dds::Client<msg::GrabRequest, msg::ColumnReply>> grab_;
  std::unique_ptr<AfServer> server_;
  std::thread worker_;
  std::atomic<bool> running_{false};
  std::atomic<bool> cancel_{false};
  std::atomic<uint64_t> run_id_{0};
  uint64_t progress_seq_ = 0;
  double last_column_wd_mm_ = 0;  // worker thread only
  std::unique_ptr<dds::Reader<msg::DfdModel>> dfd_model_;
  std::optional<msg::DfdModel> dfd_optics_;        // worker thread only: latest with optics
  std::optional<LearnedDepthOfField> learned_;     // worker thread only: from the own sweep
  std::string why_unused_;
};

}  // namespace
}  // namespace semvs::autofocus

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "autofocus", "autofocus service (thesis ch. 6)",
                                 [] { return std::make_unique<semvs::autofocus::AutofocusService>(); },
                                 semvs::autofocus::ServiceOptionTable().Help());
}
