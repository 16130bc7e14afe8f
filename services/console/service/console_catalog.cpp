// The console's channel and service catalogue (console_catalog.h).
#include "service/console_catalog.h"

#include "AutofocusPubSubTypes.h"
#include "CalibrationPubSubTypes.h"
#include "DfdPubSubTypes.h"
#include "ImagePubSubTypes.h"
#include "ImagingPubSubTypes.h"
#include "ServoPubSubTypes.h"
#include "StagePubSubTypes.h"
#include "SupervisorPubSubTypes.h"
#include "TrackerPubSubTypes.h"
#include "semvs/dds/topics.h"
#include "service/msg_json.h"

namespace semvs::console {
namespace {

std::string CompressedImageSchema() {
  return SchemaFromExample({{"timestamp", {{"sec", 0}, {"nsec", 0}}}, {"frame_id", ""}, {"format", ""}, {"data", ""},
                            {"seq", 0}, {"width", 0}, {"height", 0}},
                           "foxglove.CompressedImage");
}

template <typename Req, typename Rep>
Service Describe(uint32_t id, const std::string& topic, const std::string& type) {
  std::string name = ChannelTopic(topic);  // "/semvs/supervisor/request" → "/semvs/supervisor"
  const std::string suffix = "/request";
  if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
    name.resize(name.size() - suffix.size());
  return Service{id, name, "semvs.msg." + type, SchemaOf<Req>("semvs.msg." + type),
                 SchemaOf<Rep>("semvs.msg." + type + "Reply"), true};
}

}  // namespace

std::string ChannelTopic(const std::string& dds_topic) { return dds_topic.substr(2); }

std::vector<Channel> ConsoleChannels() {
  namespace t = dds::topics;
  auto ch = [](uint32_t id, const std::string& topic, const std::string& type, std::string schema, bool frame = false) {
    return Channel{id, topic, "json", type, std::move(schema), frame};
  };
  return {
      ch(kChHealth, ChannelTopic(t::kHealth), "semvs.msg.Health", SchemaOf<msg::Health>("semvs.msg.Health")),
      ch(kChStageState, ChannelTopic(t::kStageState), "semvs.msg.StageState", SchemaOf<msg::StageState>("semvs.msg.StageState")),
      ch(kChStageStop, ChannelTopic(t::kStageStop), "semvs.msg.StageStop", SchemaOf<msg::StageStop>("semvs.msg.StageStop")),
      ch(kChImagingState, ChannelTopic(t::kImagingState), "semvs.msg.ColumnState", SchemaOf<msg::ColumnState>("semvs.msg.ColumnState")),
      ch(kChFrame, ChannelTopic(t::kImagingFrame), "foxglove.RawImage",
         SchemaFromExample(FrameToJson(msg::Frame()), "foxglove.RawImage"), true),
      ch(kChFrameCompressed, ChannelTopic(t::kImagingFrame) + "/compressed", "foxglove.CompressedImage",
         CompressedImageSchema(), true),
      ch(kChImageRaw, ChannelTopic(t::kImagingImageRaw), "foxglove.RawImage",
         SchemaFromExample(ImageRawToJson(sensor_msgs::msg::Image()), "foxglove.RawImage"), true),
      ch(kChDfdEstimate, ChannelTopic(t::kDfdEstimate), "semvs.msg.SharpnessEstimate",
         SchemaOf<msg::SharpnessEstimate>("semvs.msg.SharpnessEstimate")),
      ch(kChDfdModel, ChannelTopic(t::kDfdModel), "semvs.msg.DfdModel", SchemaOf<msg::DfdModel>("semvs.msg.DfdModel")),
      ch(kChServoOutput, ChannelTopic(t::kServoOutput), "semvs.msg.ServoOutput", SchemaOf<msg::ServoOutput>("semvs.msg.ServoOutput")),
      ch(kChServoDesired, ChannelTopic(t::kServoDesired), "semvs.msg.ServoDesired", SchemaOf<msg::ServoDesired>("semvs.msg.ServoDesired")),
      ch(kChErrorImage, "/semvs/servo/error_image/compressed", "foxglove.CompressedImage", CompressedImageSchema(), true),
      ch(kChAutofocusProgress, ChannelTopic(t::kAutofocusProgress), "semvs.msg.AutofocusProgress",
         SchemaOf<msg::AutofocusProgress>("semvs.msg.AutofocusProgress")),
      ch(kChCalibrationResult, ChannelTopic(t::kCalibrationResult), "semvs.msg.CalibrationResult",
         SchemaOf<msg::CalibrationResult>("semvs.msg.CalibrationResult")),
      ch(kChTrackerState, ChannelTopic(t::kTrackerState), "semvs.msg.TrackerState", SchemaOf<msg::TrackerState>("semvs.msg.TrackerState")),
      ch(kChSupervisorStatus, ChannelTopic(t::kSupervisorStatus), "semvs.msg.SupervisorStatus",
         SchemaOf<msg::SupervisorStatus>("semvs.msg.SupervisorStatus")),
      ch(kChServices, "/semvs/console/services", "semvs.console.ServiceTable",
         SchemaFromExample({{"services", json::array({{{"service", ""}, {"alive", true}, {"lifecycle", ""}, {"level", ""},
                                                        {"message", ""}, {"pid", 0}, {"host", ""}, {"age_s", 0.0}}})}},
                           "semvs.console.ServiceTable")),
      ch(kChReplies, "/semvs/console/replies", "semvs.console.Reply",
         SchemaFromExample({{"service", ""}, {"call_id", 0}, {"final", true}, {"reply", json::object()}},
                           "semvs.console.Reply")),
  };
}

std::vector<Service> ConsoleServices() {
  namespace t = dds::topics;
  json stop_example = {{"reason", ""}};
  return {
      Describe<msg::SupervisorRequest, msg::SupervisorReply>(kSvSupervisor, t::kSupervisorRequest, "SupervisorRequest"),
      Describe<msg::StageCommand, msg::StageReply>(kSvStage, t::kStageCommand, "StageCommand"),
      Service{kSvStageStop, ChannelTopic(t::kStageStop), "semvs.msg.StageStop",
              SchemaFromExample(stop_example, "semvs.msg.StageStop"),
              SchemaFromExample({{"ok", true}}, "semvs.console.Ok"), true},
      Describe<msg::AutofocusRequest, msg::AutofocusReply>(kSvAutofocus, t::kAutofocusRequest, "AutofocusRequest"),
      Describe<msg::ColumnCommand, msg::ColumnReply>(kSvImagingCommand, t::kImagingCommand, "ColumnCommand"),
      Describe<msg::GrabRequest, msg::ColumnReply>(kSvImagingGrab, t::kImagingGrab, "GrabRequest"),
      Describe<msg::DfdRequest, msg::DfdReply>(kSvDfd, t::kDfdRequest, "DfdRequest"),
      Describe<msg::ServoRequest, msg::ServoReply>(kSvServo, t::kServoRequest, "ServoRequest"),
      Describe<msg::CalibrationRequest, msg::CalibrationReply>(kSvCalibration, t::kCalibrationRequest, "CalibrationRequest"),
      Describe<msg::TrackerRequest, msg::TrackerReply>(kSvTracker, t::kTrackerRequest, "TrackerRequest"),
  };
}

CallBridges MakeCallBridges(dds::Participant& p, const ConsoleOptions& o) {
  namespace t = dds::topics;
  CallTimeouts to;
  to.first = std::chrono::milliseconds(static_cast<int64_t>(o.call_timeout_s * 1000));
  to.run = std::chrono::milliseconds(static_cast<int64_t>(o.run_timeout_s * 1000));
  CallBridges b;
  b[kSvSupervisor] = std::make_unique<ClientBridge<msg::SupervisorRequest, msg::SupervisorReply>>(p, t::kSupervisorRequest, to);
  b[kSvStage] = std::make_unique<ClientBridge<msg::StageCommand, msg::StageReply>>(p, t::kStageCommand, to);
  b[kSvAutofocus] = std::make_unique<ClientBridge<msg::AutofocusRequest, msg::AutofocusReply>>(p, t::kAutofocusRequest, to);
  b[kSvImagingCommand] = std::make_unique<ClientBridge<msg::ColumnCommand, msg::ColumnReply>>(p, t::kImagingCommand, to);
  b[kSvImagingGrab] = std::make_unique<ClientBridge<msg::GrabRequest, msg::ColumnReply>>(p, t::kImagingGrab, to);
  b[kSvDfd] = std::make_unique<ClientBridge<msg::DfdRequest, msg::DfdReply>>(p, t::kDfdRequest, to);
  b[kSvServo] = std::make_unique<ClientBridge<msg::ServoRequest, msg::ServoReply>>(p, t::kServoRequest, to);
  b[kSvCalibration] = std::make_unique<ClientBridge<msg::CalibrationRequest, msg::CalibrationReply>>(p, t::kCalibrationRequest, to);
  b[kSvTracker] = std::make_unique<ClientBridge<msg::TrackerRequest, msg::TrackerReply>>(p, t::kTrackerRequest, to);
  return b;
}

}  // namespace semvs::console
