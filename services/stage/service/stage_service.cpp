// The stage service adapter: a thin DDS adapter around a StageBackend, shared
// by semvs-stage (backend "sim") and the hardware bridges (semvs-bridge-*).
// Topics, command semantics and the state machine: docs/stage.md. Everything
// below runs on the dispatcher thread except WatchListener's callbacks, which
// only Post() to it.
#include <fastdds/rtps/common/InstanceHandle.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>

#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/identity.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/topics.h"
#include "semvs/stage/backend.h"
#include "stage_options.h"
#include "stage_adapter.h"
#include "stage_msg.h"

namespace semvs::stage {
namespace {

namespace fdds = eprosima::fastdds::dds;

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Sees the command writers of every requester: liveliness lost or unmatched
// means that requester's participant is gone (crashed, killed, unplugged).
class WatchListener : public fdds::DataReaderListener {
 public:
  explicit WatchListener(std::function<void(std::string)> lost) : lost_(std::move(lost)) {}
  void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override {
    spdlog::debug("stage: command writer liveliness: alive {} ({:+}), not alive {} ({:+}), writer {}", s.alive_count,
                  s.alive_count_change, s.not_alive_count, s.not_alive_count_change,
                  dds::WriterPrefixOf(s.last_publication_handle));
    if (s.not_alive_count_change > 0) lost_(dds::WriterPrefixOf(s.last_publication_handle));
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
    spdlog::debug("stage: command writers matched {} ({:+}), writer {}", s.current_count, s.current_count_change,
                  dds::WriterPrefixOf(s.last_publication_handle));
    if (s.current_count_change < 0) lost_(dds::WriterPrefixOf(s.last_publication_handle));
  }

 private:
  std::function<void(std::string)> lost_;
};

class StageService : public dds::ManagedService {
 public:
  explicit StageService(StageBackendSpec spec) : ManagedService("stage"), spec_(std::move(spec)) {}

 protected:
  Status OnConfigure(const YAML::Node& config) override {
    // an InputError becomes InvalidInput in ManagedService::Configure
    options_ = AdapterOptionTable(spec_.name, spec_.section, spec_.executable).Parse(config);
    if (options_.backend.empty()) options_.backend = spec_.name;
    // Bad backend options throw InputError (-> InvalidInput); a backend that
    // cannot start (e.g. its controller does not answer) throws anything else.
    try {
      backend_ = spec_.make(config[spec_.section], NowS());
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {
      return Failed(std::string("backend ") + spec_.name + ": " + e.what());
    }

    dds_ = std::make_unique<DdsEntities>();
    dds_->state = participant().MakeWriter<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
    dds_->stop = participant().MakeReader<msg::StageStop>(dds::topics::kStageStop, dds::qos::kCommand);
    dispatcher().On<msg::StageStop>(*dds_->stop, [this](const msg::StageStop& m, const dds::SampleInfo&) { OnStop(m); });
    dds_->server = std::make_unique<dds::Server<msg::StageCommand, msg::StageReply>>(
        participant(), dispatcher(), dds::topics::kStageCommand,
        [this](const msg::StageCommand& req, msg::StageReply* rep) { OnCommand(req, rep); });

    watch_listener_ = std::make_unique<WatchListener>([this](std::string prefix) {
      dispatcher().Post([this, prefix] { OnRequesterLost(prefix); });
    });
    fdds::Topic* topic = participant().TopicFor<msg::StageCommand>(dds::RequestTopic(dds::topics::kStageCommand));
    fdds::StatusMask mask = fdds::StatusMask::liveliness_changed();
    mask << fdds::StatusMask::subscription_matched();
    watch_ = participant().subscriber()->create_datareader_with_profile(topic, dds::qos::kCommand,
                                                                        watch_listener_.get(), mask);
    if (!watch_) return Failed("cannot create the requester-liveliness reader");

    const auto period = std::chrono::milliseconds(std::max(1, static_cast<int>(1000.0 / options_.rate_hz)));
    dispatcher().Every(period, [this] { Tick(); }, "state");
    spdlog::info("stage: backend {}, state at {} Hz, device {}", backend_->Name(), options_.rate_hz,
                 options_.device_id);
    Tick();  // the first state sample, for late joiners (transient local)
    return Status::Ok();
  }

  void OnDeactivate() override {
    try {
      if (backend_) {
        StopBackend("service deactivating");
        Tick();
      }
    } catch (const std::exception& e) {
      spdlog::error("stage: while stopping on deactivate: {}", e.what());
    }
  }

  void OnShutdown() override {
    if (watch_) {
      watch_->set_listener(nullptr);
      participant().subscriber()->delete_datareader(watch_);
      watch_ = nullptr;
    }
    dds_.reset();
  }

 private:
  // A command waiting for its terminal reply (done / aborted).
  struct Pending {
    msg::StageCommand request;
  };

  void OnCommand(const msg::StageCommand& req, msg::StageReply* rep) {
    const double now = NowS();
    Command cmd = FromMsg(req, next_id_ + 1);  // InputError (unknown kind) -> REFUSED
    const Status st = backend_->Execute(cmd, now);
    rep->pose(dds::ToMsg(last_status_.pose));
    if (!st.ok()) {
      dds::SetReplyStatus(rep, req.id(), msg::REPLY_REFUSED, st.ToString());
      rep->phase(msg::STAGE_REPLY_REFUSED);
      spdlog::info("stage: refused {} request {} from {}: {}", ToString(cmd.kind), req.id().request_id(),
                   req.id().requester(), st.ToString());
      return;
    }
    ++next_id_;
    last_request_id_ = req.id().request_id();
    if (cmd.kind == CommandKind::kVelocity) {
      // A renewal ends its predecessor without a terminal reply (docs/stage.md).
      if (velocity_id_ != 0) pending_.erase(velocity_id_);
      velocity_id_ = cmd.id;
      velocity_owner_ = cmd.requester;
      velocity_deadline_s_ = now + cmd.timeout_s;
      spdlog::debug("stage: velocity request {} from {}", req.id().request_id(), req.id().requester());
    } else {
      velocity_owner_.clear();
      spdlog::info("stage: accepted {} request {} from {}", ToString(cmd.kind), req.id().request_id(),
                   req.id().requester());
    }
    pending_[cmd.id] = Pending{req};
    dds::SetReplyStatus(rep, req.id(), msg::REPLY_ACCEPTED, "accepted");
    rep->phase(msg::STAGE_REPLY_ACCEPTED);
    // After the server has written "accepted": poll, reply done if it already
    // is (kFast), publish the changed state.
    dispatcher().Post([this] { Tick(); });
  }

  void OnStop(const msg::StageStop& m) {
    if (m.device_id() != options_.device_id) return;
    StopBackend("stop topic" + (m.reason().empty() ? std::string() : ": " + m.reason()));
    Tick();
  }

  void OnRequesterLost(const std::string& prefix) {
    if (velocity_owner_.empty() || prefix != velocity_owner_) return;
    spdlog::warn("stage: commanding participant {} lost during a velocity motion: stopping", prefix);
    StopBackend("commanding participant " + prefix + " lost");
    Tick();
  }

  void StopBackend(const std::string& reason) {
    backend_->Stop(reason, NowS());
    velocity_owner_.clear();
  }

  void Tick() {
    const double now = NowS();
    StageReport report = backend_->Poll(now);
    HandleEvents(report);
    // Second watchdog, independent of the backend's: a velocity motion past its
    // deadline (plus grace) is stopped here even if the backend failed to.
    if (!velocity_owner_.empty() && now > velocity_deadline_s_ + options_.watchdog_grace_s &&
        report.status.motion == MotionPhase::kMoving) {
      spdlog::warn("stage: backend still moving {:.3f} s after the velocity deadline: service watchdog stops it",
                   now - velocity_deadline_s_);
      StopBackend("service watchdog: velocity not renewed in time");
      report = backend_->Poll(now);
      HandleEvents(report);
    }
    // A backend fault is the service's health too (cleared when acknowledged).
    if (report.status.fault != last_status_.fault) {
      if (report.status.fault.empty())
        ReportOk("fault acknowledged");
      else
        ReportError("stage fault: " + report.status.fault);
    }
    last_status_ = report.status;
    dds_->state->Write(ToMsg(report.status, options_.device_id, ++seq_, last_request_id_));
  }

  void HandleEvents(const StageReport& report) {
    for (const CommandEvent& e : report.events) {
      if (e.command_id == velocity_id_) {
        velocity_id_ = 0;
        velocity_owner_.clear();
      }
      auto it = pending_.find(e.command_id);
      if (it == pending_.end()) continue;
      msg::StageReply rep;
      rep.pose(dds::ToMsg(e.pose));
      if (e.kind == EventKind::kDone) {
        dds::SetReplyStatus(&rep, it->second.request.id(), msg::REPLY_OK, e.reason);
        rep.phase(msg::STAGE_REPLY_DONE);
      } else {
        dds::SetReplyStatus(&rep, it->second.request.id(), msg::REPLY_CANCELLED, e.reason);
        rep.phase(msg::STAGE_REPLY_ABORTED);
        spdlog::info("stage: request {} aborted: {}", it->second.request.id().request_id(), e.reason);
      }
      dds_->server->Reply(it->second.request, rep);
      pending_.erase(it);
    }
  }

  StageBackendSpec spec_;
  AdapterOptions options_;
  std::unique_ptr<StageBackend> backend_;
  // Every DDS entity of the adapter, made in OnConfigure, dropped at once (reverse order) in OnShutdown.
  struct DdsEntities {
    std::unique_ptr<dds::Writer<msg::StageState>> state;
    std::unique_ptr<dds::Reader<msg::StageStop>> stop;
    std::unique_ptr<dds::Server<msg::StageCommand, msg::StageReply>> server;
  };
  std::unique_ptr<DdsEntities> dds_;
  std::unique_ptr<WatchListener> watch_listener_;
  fdds::DataReader* watch_ = nullptr;

  std::map<uint64_t, Pending> pending_;  // internal command id -> request
  uint64_t next_id_ = 0;
  uint64_t last_request_id_ = 0;
  uint64_t seq_ = 0;
  StageStatus last_status_;
  uint64_t velocity_id_ = 0;       // the velocity command in force (internal id)
  std::string velocity_owner_;     // its requester while it moves the stage
  double velocity_deadline_s_ = 0;
};

}  // namespace

std::unique_ptr<dds::ManagedService> MakeStageService(StageBackendSpec spec) {
  SEMVS_THROW_UNLESS(spec.make, "stage service: a backend spec needs a factory");
  return std::make_unique<StageService>(std::move(spec));
}

}  // namespace semvs::stage

