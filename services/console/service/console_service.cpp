// semvs-console: the operator console and Foxglove WebSocket gateway.
//
// Reads every semvs topic over DDS (its participant comes from ManagedService,
// so it inherits the deployment's profile and, where enabled, DDS-Security
// with the "console" identity) and offers each as a foxglove.websocket.v1
// channel (JSON messages, JSON Schema), plus derived views: the frame
// downsampled and compressed, |I − I*| against the servo's desired image, the
// service table, and the later replies of calls made through the gateway.
// The request/reply pairs are offered as services. The same port serves the
// console page (web/, embedded at build time) and the run reports.
//
// On activation it prints exactly one line on stdout:
//   {"url": "http://ADDR:PORT/?token=T", "ws": "ws://ADDR:PORT/", "token": "T"}
// Docs: docs/console.md.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>

#include <unistd.h>

#include <spdlog/spdlog.h>

#include "AutofocusPubSubTypes.h"
#include "CalibrationPubSubTypes.h"
#include "DfdPubSubTypes.h"
#include "ImagePubSubTypes.h"
#include "ImagingPubSubTypes.h"
#include "ServoPubSubTypes.h"
#include "StagePubSubTypes.h"
#include "SupervisorPubSubTypes.h"
#include "TrackerPubSubTypes.h"
#include "semvs/common/yaml_options.h"
#include "semvs/console/options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/health.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/dds/identity.h"
#include "semvs/dds/writer_binding.h"
#include "service/calls.h"
#include "service/console_catalog.h"
#include "service/gateway.h"
#include "service/http_routes.h"
#include "service/msg_json.h"

namespace semvs::console {
namespace {

using namespace std::chrono_literals;

uint64_t NowNs() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

class ConsoleService : public dds::ManagedService {
 public:
  ConsoleService() : ManagedService("console") {}

  void AddCliOptions(CLI::App& app) override {
    app.add_option("--port", cli_port_, "TCP port of the page and the WebSocket (0: any free port; default 8765)");
    app.add_option("--bind", cli_bind_, "address to listen on (default 127.0.0.1)");
    app.add_option("--token", cli_token_, "access token for commands (default: a fresh random one)");
    app.add_flag("--view-without-token", cli_view_, "accept clients without the token, view only");
    app.add_option("--reports-dir", cli_reports_, "run reports folder (the supervisor's report_dir)");
  }

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    o_ = ReadConsoleOptions(config);
    if (cli_port_) o_.port = *cli_port_;
    if (cli_bind_) o_.bind = *cli_bind_;
    if (cli_token_) o_.token = *cli_token_;
    if (cli_view_) o_.view_without_token = true;
    if (cli_reports_) o_.reports_dir = *cli_reports_;
    std::string why;
    if (!o_.IsValid(&why)) return InvalidInput("console options: " + why);
    if (o_.token.empty()) o_.token = NewToken();
    if (!IsLoopback(o_.bind)) spdlog::warn("console: listening on {} (not loopback), as told", o_.bind);
    dds_ = std::make_unique<DdsEntities>();
    MakeReaders();
    dds_->bridges = MakeCallBridges(participant(), o_);
    GatewayOptions g;
    g.bind = o_.bind;
    g.port = static_cast<uint16_t>(o_.port);
    g.token = o_.token;
    g.view_without_token = o_.view_without_token;
    g.max_clients = static_cast<size_t>(o_.max_clients);
    g.limits.max_message_bytes = static_cast<size_t>(o_.max_message_bytes);
    g.delivery = o_.delivery;
    gateway_ = std::make_unique<Gateway>(
        g, ConsoleChannels(), ConsoleServices(),
        [this](uint64_t client, const Service& s, const ServiceCall& c) { OnCall(client, s, c); },
        [this](const std::string& target, bool authorized) {
          return ServeHttp(target, authorized || o_.view_without_token, o_.reports_dir);
        },
        [this](uint32_t channel) { dispatcher().Post([this, channel] { Republish(channel); }); });
    dispatcher().Every(std::chrono::milliseconds(o_.health_period_ms), [this] { PublishServiceTable(); }, "services");
    return Status::Ok();
  }

  Status OnActivate() override {
    if (Status s = gateway_->Start(); !s.ok()) return s;
    const std::string host = o_.bind.find(':') != std::string::npos ? "[" + o_.bind + "]" : o_.bind;
    const std::string addr = host + ":" + std::to_string(gateway_->port());
    std::printf("{\"url\": \"http://%s/?token=%s\", \"ws\": \"ws://%s/\", \"token\": \"%s\"}\n", addr.c_str(),
                o_.token.c_str(), addr.c_str(), o_.token.c_str());
    std::fflush(stdout);
    spdlog::info("console: serving on http://{}/ ({} channels, {} services)", addr, ConsoleChannels().size(), ConsoleServices().size());
    return Status::Ok();
  }

  void OnDeactivate() override {
    calls_.StopAll();
    if (gateway_) gateway_->Stop();
  }

  void OnShutdown() override {
    calls_.StopAll();
    gateway_.reset();
    dds_.reset();
  }

 private:
  struct Latest {
    uint64_t t_ns = 0;
    msg::MsgHeader header;
    cv::Mat image;
    msg::Frame msg;
  };

  // Forwards every sample of `topic` to channel `id` (cached per `key`);
  // with `from`, only samples of that service's writer once it is bound
  // (writer_binding.h, lenient), the others counted and dropped.
  template <typename T>
  void Forward(uint32_t id, const std::string& topic, const std::string& qos,
               std::function<std::string(const T&)> key = nullptr, const std::string& from = "") {
    auto reader = participant().MakeReader<T>(topic, qos);
    std::shared_ptr<dds::WriterBinding> binding;
    if (!from.empty()) binding = std::make_shared<dds::WriterBinding>(*dds_->health_monitor, from, topic, false);
    dispatcher().On<T>(*reader, [this, id, key, binding](const T& m, const dds::SampleInfo& info) {
      if (binding && !binding->Accept(info)) return;
      gateway_->Publish(id, NowNs(), std::make_shared<const std::string>(ToJson(m).dump()), key ? key(m) : "");
    });
    dds_->readers.push_back(std::shared_ptr<void>(std::move(reader)));
  }

  void MakeReaders() {
    namespace t = dds::topics;
    namespace q = dds::qos;
    dds_->health_monitor = std::make_unique<dds::HealthMonitor>(participant());
    // Health: only from a participant that may speak for the service it names (health.h).
    auto health = participant().MakeReader<msg::Health>(t::kHealth, q::kHealth);
    dispatcher().On<msg::Health>(*health, [this](const msg::Health& h, const dds::SampleInfo& info) {
      const std::string service = h.service().to_string();
      if (!dds_->health_monitor->MaySpeakFor(service, dds::WriterPrefixOf(info.publication_handle))) return;
      gateway_->Publish(kChHealth, NowNs(), std::make_shared<const std::string>(ToJson(h).dump()), service);
    });
    dds_->readers.push_back(std::shared_ptr<void>(std::move(health)));
    Forward<msg::StageState>(kChStageState, t::kStageState, q::kState,
                             [](const msg::StageState& s) { return std::to_string(s.device_id()); }, "stage");
    Forward<msg::StageStop>(kChStageStop, t::kStageStop, q::kCommand);
    Forward<msg::ColumnState>(kChImagingState, t::kImagingState, q::kState, nullptr, "imaging");
    Forward<msg::SharpnessEstimate>(kChDfdEstimate, t::kDfdEstimate, q::kImageReliable, nullptr, "dfd");
    Forward<msg::DfdModel>(kChDfdModel, t::kDfdModel, q::kState, nullptr, "dfd");
    Forward<msg::ServoOutput>(kChServoOutput, t::kServoOutput, q::kImageReliable, nullptr, "servo");
    Forward<msg::AutofocusProgress>(kChAutofocusProgress, t::kAutofocusProgress, q::kCommand);
    Forward<msg::CalibrationResult>(kChCalibrationResult, t::kCalibrationResult, q::kState);
    Forward<msg::TrackerState>(kChTrackerState, t::kTrackerState, q::kImageReliable, nullptr, "tracker");
    Forward<msg::SupervisorStatus>(kChSupervisorStatus, t::kSupervisorStatus, q::kCommand);

    auto desired = participant().MakeReader<msg::ServoDesired>(t::kServoDesired, q::kState);
    dispatcher().On<msg::ServoDesired>(*desired, [this](const msg::ServoDesired& m, const dds::SampleInfo&) {
      gateway_->Publish(kChServoDesired, NowNs(), std::make_shared<const std::string>(ToJson(m).dump()));
      OnDesired(m);
    });
    dds_->readers.push_back(std::shared_ptr<void>(std::move(desired)));

    // Frames: best effort on the gateway's side, so a slow gateway never
    // holds the imaging writer's history.
    auto frames = participant().MakeReader<msg::Frame>(t::kImagingFrame, q::kImageStream);
    dispatcher().On<msg::Frame>(*frames, [this](const msg::Frame& m, const dds::SampleInfo&) { OnFrame(m); });
    dds_->readers.push_back(std::shared_ptr<void>(std::move(frames)));
    auto raw = participant().MakeReader<sensor_msgs::msg::Image>(t::kImagingImageRaw, q::kImageStream);
    dispatcher().On<sensor_msgs::msg::Image>(*raw, [this](const sensor_msgs::msg::Image& m, const dds::SampleInfo&) {
      if (gateway_->subscribers(kChImageRaw) > 0)
        gateway_->Publish(kChImageRaw, NowNs(), std::make_shared<const std::string>(ImageRawToJson(m).dump()));
    });
    dds_->readers.push_back(std::shared_ptr<void>(std::move(raw)));

    dds_->stop_writer = participant().MakeWriter<msg::StageStop>(t::kStageStop, q::kCommand);
  }

  // ---- frames, previews, |I − I*| ----
  void OnFrame(const msg::Frame& m) {
    const uint64_t t_ns = NowNs();
    auto frame = dds::FromMsg(m);
    if (!frame.ok()) {
      ReportError("frame " + std::to_string(m.header().seq()) + ": " + frame.status().message());
      return;
    }
    recent_.push_back({m.header().seq(), frame->image});
    if (recent_.size() > 16) recent_.pop_front();
    if (desired_seq_ && *desired_seq_ == m.header().seq()) desired_ = frame->image, desired_seq_.reset();
    last_ = Latest{t_ns, m.header(), frame->image, m};
    PublishFrameViews(kChFrame);
    PublishFrameViews(kChFrameCompressed);
    PublishFrameViews(kChErrorImage);
  }

  void OnDesired(const msg::ServoDesired& m) {
    desired_ = cv::Mat();
    desired_seq_.reset();
    if (!m.is_set()) return;
    for (const auto& [seq, image] : recent_)
      if (seq == m.frame_seq()) desired_ = image;
    if (desired_.empty()) desired_seq_ = m.frame_seq();  // its frame may still come
  }

  json CompressedJson(const Latest& l, const std::vector<uint8_t>& bytes, int width, int height) const {
    return {{"timestamp", {{"sec", l.header.stamp().sec()}, {"nsec", l.header.stamp().nanosec()}}},
            {"frame_id", l.header.frame_id()}, {"format", o_.preview.format}, {"data", Base64(bytes.data(), bytes.size())},
            {"seq", l.header.seq()}, {"width", width}, {"height", height}};
  }

  // Encodes the latest frame for `channel` when someone watches it.
  void PublishFrameViews(uint32_t channel) {
    if (!last_ || gateway_->subscribers(channel) == 0) return;
    const Latest& l = *last_;
    std::shared_ptr<const std::string> payload;
    if (channel == kChFrame) {
      payload = std::make_shared<const std::string>(FrameToJson(l.msg).dump());
    } else {
      cv::Mat image = l.image;
      if (channel == kChErrorImage) {
        if (desired_.empty()) return;
        auto diff = AbsoluteError(l.image, desired_);
        if (!diff.ok()) return;
        image = *diff;
      }
      auto bytes = EncodePreview(image, o_.preview);
      if (!bytes.ok()) return;
      payload = std::make_shared<const std::string>(CompressedJson(l, *bytes, image.cols, image.rows).dump());
    }
    gateway_->Publish(channel, l.t_ns, std::move(payload));
  }

  void Republish(uint32_t channel) {
    if (channel == kChFrame || channel == kChFrameCompressed || channel == kChErrorImage) PublishFrameViews(channel);
  }

  void PublishServiceTable() {
    json list = json::array();
    const auto now = dds::Clock::now();
    for (const auto& [name, h] : dds_->health_monitor->Snapshot()) {
      json j = ToJson(h.last);
      // This process is alive by definition (its own health writer is not
      // seen through liveliness by its own participant's reader).
      j["alive"] = h.alive || (name == this->name() && h.last.pid() == static_cast<uint32_t>(getpid()));
      j["age_s"] = std::chrono::duration<double>(now - h.updated).count();
      j.erase("header");
      list.push_back(j);
    }
    gateway_->Publish(kChServices, NowNs(), std::make_shared<const std::string>(json{{"services", list}}.dump()));
  }

  // On the gateway's io thread: hand the call to a worker.
  void OnCall(uint64_t client, const Service& service, const ServiceCall& call) {
    const bool launched = calls_.Launch([this, client, service, call](const std::atomic<bool>& stop) {
      RunCall(client, service, call, stop);
    });
    if (!launched) gateway_->SendServiceFailure(client, service.id, call.call_id, "busy: too many calls in flight");
  }

  // On a worker thread.
  void RunCall(uint64_t client, const Service& service, const ServiceCall& call, const std::atomic<bool>& stop) {
    const uint32_t sid = service.id, cid = call.call_id;
    try {
      const json request = json::parse(call.payload.empty() ? std::string("{}") : call.payload);
      spdlog::info("console: client {} calls {} {}", client, service.name, request.dump());
      if (sid == kSvStageStop) {
        StopStage(request);
        gateway_->SendServiceResponse(client, sid, cid, json{{"ok", true}}.dump());
        return;
      }
      auto it = dds_->bridges.find(sid);
      SEMVS_THROW_UNLESS(it != dds_->bridges.end(), "no bridge for service " << sid);
      it->second->Run(
          request, [&](const json& rep) {
            gateway_->SendServiceResponse(client, sid, cid, rep.dump());
            PublishReply(service, cid, rep);
          },
          [&](const json& rep) { PublishReply(service, cid, rep); }, stop);
    } catch (const json::exception& e) {
      gateway_->SendServiceFailure(client, sid, cid, std::string("malformed JSON request: ") + e.what());
    } catch (const std::exception& e) {
      gateway_->SendServiceFailure(client, sid, cid, e.what());
    }
  }

  void PublishReply(const Service& service, uint32_t call_id, const json& rep) {
    const bool final = rep["status"]["code"] != "REPLY_ACCEPTED";
    json j = {{"service", service.name}, {"call_id", call_id}, {"final", final}, {"reply", rep}};
    gateway_->Publish(kChReplies, NowNs(), std::make_shared<const std::string>(j.dump()), service.name);
  }

  void StopStage(const json& request) {
    SEMVS_THROW_UNLESS(request.is_object(), "stage stop request must be a JSON object");
    msg::StageStop s;
    s.device_id(o_.device_id);
    s.header().stamp(dds::NowTime());
    const std::string reason = request.contains("reason") && request["reason"].is_string()
                                   ? request["reason"].get<std::string>() : "";
    s.reason("console: " + (reason.empty() ? std::string("operator stop") : reason));
    SEMVS_THROW_UNLESS(dds_->stop_writer->Write(s), "the stop sample was not written");
    spdlog::warn("console: STAGE STOP sent ({})", s.reason());
  }

  ConsoleOptions o_;
  std::optional<int> cli_port_;
  std::optional<std::string> cli_bind_, cli_token_, cli_reports_;
  bool cli_view_ = false;

  // Every DDS entity of the adapter, made in OnConfigure, dropped at once in OnShutdown.
  struct DdsEntities {
    std::unique_ptr<dds::HealthMonitor> health_monitor;  // first: the readers' bindings consult it
    std::vector<std::shared_ptr<void>> readers;  // one per forwarded topic
    std::unique_ptr<dds::Writer<msg::StageStop>> stop_writer;
    CallBridges bridges;
  };
  std::unique_ptr<DdsEntities> dds_;
  CallRunner calls_{16};
  std::unique_ptr<Gateway> gateway_;

  std::deque<std::pair<uint64_t, cv::Mat>> recent_;
  cv::Mat desired_;
  std::optional<uint64_t> desired_seq_;
  std::optional<Latest> last_;
};

}  // namespace
}  // namespace semvs::console

int main(int argc, char** argv) {
  return semvs::dds::ServiceMain(argc, argv, "console", "operator console and Foxglove WebSocket gateway",
                                 [] { return std::make_unique<semvs::console::ConsoleService>(); },
                                 semvs::console::ConsoleOptionTable().Help());
}
