// semvs-servo: the DDS adapter around the photometric servo core.
//
//  in   rt/semvs/imaging/frame        Frame (image_reliable)
//  out  rt/semvs/servo/output         ServoOutput per consumed frame, tagged
//                                     with the frame's seq (image_reliable)
//  out  rt/semvs/servo/desired        ServoDesired (state: transient local)
//  req  rt/semvs/servo/request_*      ServoRequest / ServoReply
//  in   rt/semvs/calibration/hand_eye HandEyeResult (state): with
//                                     camera_T_stage=calibrated (default) the
//                                     desired image is built with the
//                                     calibrated c_R_F when one was published
//                                     (hand_eye_input.h), else the nominal one
//
// A frame that cannot be served (wrong size, bad encoding, servo refusal)
// gives a ServoOutput with status REPLY_ERROR, a zero twist and dof_mask 0 —
// never a twist to apply — and an error on the health topic.
#include <algorithm>
#include <memory>
#include <optional>
#include <string>

#include <spdlog/spdlog.h>

#include "semvs/common/check.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/dds/writer_binding.h"
#include "semvs/servo/photometric.h"
#include "depth_map_input.h"
#include "hand_eye_input.h"
#include "servo_msg.h"
#include "servo_options.h"

#include <chrono>

namespace semvs::servo {
namespace {

// Wall-clock seconds: the clock imaging stamps frames with.
double WallNowS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

class ServoService : public dds::ManagedService {
 public:
  ServoService() : ManagedService("servo") {}

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    options_ = LoadServiceOptions(config);  // an InputError becomes InvalidInput in ManagedService::Configure
    std::string why;
    if (!options_.feature.IsValid(&why)) return InvalidInput("feature: " + why);
    if (!options_.servo.IsValid(&why)) return InvalidInput("servo: " + why);

    dds_ = std::make_unique<DdsEntities>();
    dds_->output = participant().MakeWriter<msg::ServoOutput>(dds::topics::kServoOutput, dds::qos::kImageReliable);
    dds_->desired_topic = participant().MakeWriter<msg::ServoDesired>(dds::topics::kServoDesired, dds::qos::kState);
    dds_->frames = std::make_unique<dds::FrameInput>(
        participant(), dispatcher(), frame_transport(), [this](const dds::FrameRef& f) { OnFrame(f); },
        [this](const std::string& why) { ReportBadFrame(why); });
    // Frames only from imaging's process (writer_binding.h); lenient until
    // imaging's health is seen, so a test peer without health still feeds it.
    dds_->health = std::make_unique<dds::HealthMonitor>(participant());
    dds_->imaging = std::make_unique<dds::WriterBinding>(*dds_->health, "imaging", "imaging frames", false);
    dds_->frames->TrustOnly(dds_->imaging.get());
    dds_->server = std::make_unique<dds::Server<msg::ServoRequest, msg::ServoReply>>(
        participant(), dispatcher(), dds::topics::kServoRequest,
        [this](const msg::ServoRequest& req, msg::ServoReply* rep) { OnRequest(req, rep); });
    // A refused input sample (hand-eye result, depth map: the previous value
    // is kept) degrades the servo but leaves it serving: as ERROR, one bad
    // sample from any participant made the servo unhealthy and every run was
    // refused (issue 19, found by the DDS fuzz peer).
    if (options_.calibrated_camera_T_stage)
      dds_->hand_eye = std::make_unique<HandEyeInput>(participant(), dispatcher(),
                                                 [this](const std::string& why) { ReportDegraded(why); });
    PublishDesired();  // is_set = false, for late joiners
    if (options_.height_map_source == "topic") {
      dds_->depth_maps = participant().MakeReader<msg::DepthMap>(dds::topics::kDfdDepthMap, dds::qos::kState);
      dispatcher().On<msg::DepthMap>(*dds_->depth_maps, [this](const msg::DepthMap& m, const dds::SampleInfo&) {
        auto d = DesiredDepthFromMsg(m);
        if (!d.ok()) return ReportDegraded("depth map refused: " + d.status().message());
        topic_depth_ = std::move(d).value();
        spdlog::info("servo: depth map from {}", topic_depth_->Describe());
      });
    }
    spdlog::info("servo: {} model, law {} (L at {}), gain {}, mu {}", ToString(options_.feature.projection),
                 ToString(options_.servo.law), ToString(options_.servo.jacobian), options_.servo.gain,
                 options_.servo.mu);
    return Status::Ok();
  }

  void OnShutdown() override {
    dds_.reset();
  }

 private:
  void OnRequest(const msg::ServoRequest& req, msg::ServoReply* rep) {
    switch (req.kind()) {
      case msg::SERVO_SET_DESIRED:
        if (req.use_frame()) {
          auto frame = dds::FromMsg(req.desired());
          SEMVS_THROW_UNLESS(frame.ok(), "desired frame: " << frame.status().message());
          const std::string depth = SetDesired(*frame);
          rep->status().message("desired image set from the request (" + std::to_string(frame->image.cols) + "x" +
                                std::to_string(frame->image.rows) + "); depth: " + depth +
                                ", camera_T_stage " + CameraTStageSource());
        } else {
          take_next_ = true;
          rep->status().message("the next frame becomes the desired image");
        }
        return;
      case msg::SERVO_SET_GAINS:
        options_.servo = WithGains(req, options_.servo);
        return;
      case msg::SERVO_SET_LAW: {
        const ServoOptions o = WithLaw(req, options_.servo);
        options_.servo = o;
        state_ = ServoState{};
        rep->status().message(std::string("law ") + ToString(o.law) + " (L at " + ToString(o.jacobian) +
                              "), coarse " + (o.coarse.enabled ? "on" : "off"));
        return;
      }
      case msg::SERVO_CLEAR:
        desired_.reset();
        take_next_ = false;
        state_ = ServoState{};
        PublishDesired();
        return;
    }
    SEMVS_THROW_UNLESS(false, "unknown request kind " << int(req.kind()));
  }

  // Makes the desired image with the configured depth source; returns which depth it used.
  std::string SetDesired(const Frame& frame) {
    cv::Mat depth, mask;
    std::string source = "planar (no height map)";
    if (options_.height_map_source == "topic") {
      if (topic_depth_) {
        SEMVS_THROW_UNLESS(topic_depth_->depth_um.size() == frame.image.size(),
                           "depth map from the topic is " << topic_depth_->depth_um.cols << "x"
                                                          << topic_depth_->depth_um.rows << ", the desired frame "
                                                          << frame.image.cols << "x" << frame.image.rows);
        depth = topic_depth_->depth_um;
        mask = topic_depth_->mask;
        source = topic_depth_->Describe();
      } else {
        source = "planar (no depth map on rt/semvs/dfd/depth_map yet)";
      }
    }
    if (!options_.height_map_um.empty()) {
      SEMVS_THROW_UNLESS(options_.height_map_um.cols == frame.image.cols && options_.height_map_um.rows == frame.image.rows,
                         "height_map '" << options_.height_map_path << "' is " << options_.height_map_um.cols << "x"
                                        << options_.height_map_um.rows << ", the desired frame " << frame.image.cols
                                        << "x" << frame.image.rows);
      depth = options_.height_map_um;
      source = options_.height_map_path;
    }
    FeatureOptions feature = options_.feature;
    if (dds_->hand_eye && dds_->hand_eye->camera_R_stage()) feature.camera_T_stage.linear() = *dds_->hand_eye->camera_R_stage();
    auto d = DesiredImage::Make(frame, feature, depth, mask);
    SEMVS_THROW_UNLESS(d.ok(), d.status().message());
    desired_ = std::make_unique<DesiredImage>(*d);
    state_ = ServoState{};
    PublishDesired();
    ReportOk("desired image set; depth: " + source + ", camera_T_stage " + CameraTStageSource());
    return source;
  }

  // Where the desired image's cM_F comes from (taken when it is set).
  std::string CameraTStageSource() const {
    return dds_->hand_eye ? dds_->hand_eye->Describe() : std::string("nominal (camera_T_stage=nominal)");
  }

  void PublishDesired() { dds_->desired_topic->Write(DesiredMsg(desired_.get())); }

  // `ref.frame` may view a loaned sample: the desired image is Keep()-copied.
  void OnFrame(const dds::FrameRef& ref) {
    const auto t0 = std::chrono::steady_clock::now();
    const double frame_path_ms = (WallNowS() - ref.frame.stamp_s) * 1e3;  // imaging stamps at publish
    const Frame& frame = ref.frame;
    if (take_next_) {
      take_next_ = false;
      try {
        SetDesired(ref.Keep());
      } catch (const InputError& e) {
        ReportError(std::string("desired image refused: ") + e.what());
      }
      return;
    }
    if (!desired_) return;  // nothing to servo to: no output
    OutputStamp stamp{++seq_, frame.seq, frame_path_ms, 0};
    const ServoOutput r = ServoStep(frame, *desired_, options_.servo, state_, &workspace_);
    stamp.compute_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!r.status.ok()) {
      dds_->output->Write(ErrorMsg(r.status, stamp));
      ReportError("frame " + std::to_string(frame.seq) + ": " + r.status.ToString());
      return;
    }
    state_ = r.next_state;
    dds_->output->Write(ToMsg(r, options_.servo, stamp));
  }

  ServiceOptions options_;
  std::unique_ptr<DesiredImage> desired_;
  bool take_next_ = false;
  ServoState state_;
  ServoWorkspace workspace_;
  uint64_t seq_ = 0;
  // Every DDS entity of the adapter, made in OnConfigure, dropped at once (reverse order) in OnShutdown.
  struct DdsEntities {
    // Declared first, destroyed last: the frame input consults the binding.
    std::unique_ptr<dds::HealthMonitor> health;
    std::unique_ptr<dds::WriterBinding> imaging;
    std::unique_ptr<dds::Writer<msg::ServoOutput>> output;
    std::unique_ptr<dds::Writer<msg::ServoDesired>> desired_topic;
    std::unique_ptr<dds::FrameInput> frames;
    std::unique_ptr<dds::Reader<msg::DepthMap>> depth_maps;
    std::unique_ptr<dds::Server<msg::ServoRequest, msg::ServoReply>> server;
    std::unique_ptr<HandEyeInput> hand_eye;
  };
  std::unique_ptr<DdsEntities> dds_;
  std::optional<DesiredDepth> topic_depth_;
};

}  // namespace
}  // namespace semvs::servo

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "servo", "photometric visual servoing service",
                                 [] { return std::make_unique<semvs::servo::ServoService>(); },
                                 semvs::servo::ServiceOptionTable().Help());
}
