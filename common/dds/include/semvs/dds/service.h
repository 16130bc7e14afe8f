#pragma once
// The managed-service base every semvs service derives from:
//   unconfigured → configure → inactive → activate → active
//   active → deactivate → inactive; any → shutdown → finalized
// (the pure state machine is semvs::Lifecycle in common/core). Health is
// published on each transition and on ReportError; liveliness of the health
// writer lets monitors see a dead process. Deactivate and every exit path call
// OnDeactivate, where a service makes its hardware safe (the stage stops).
//
// ServiceMain parses the common options (--config, --domain, --profile,
// --set key=value, --log-level, --frame-transport, --help) plus the service's own, runs the
// lifecycle and the dispatcher until SIGINT/SIGTERM, and returns an exit code:
// 0 clean stop, 2 bad options, 3 configure/activate failed, 1 runtime fault.
#include <CLI/CLI.hpp>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "semvs/common/lifecycle.h"
#include "semvs/common/status.h"
#include "semvs/dds/dispatcher.h"
#include "semvs/dds/frame_transport.h"
#include "semvs/dds/health.h"
#include "semvs/dds/participant.h"

namespace semvs::dds {

enum ExitCode : int { kExitOk = 0, kExitFault = 1, kExitUsage = 2, kExitConfigure = 3 };

class ManagedService {
 public:
  explicit ManagedService(std::string name);
  virtual ~ManagedService();

  // Service-specific command-line options; bound values are applied in
  // OnConfigure (command line overrides the YAML config).
  virtual void AddCliOptions(CLI::App& app) {}

  // Lifecycle transitions; each returns an error status when refused.
  Status Configure(const ParticipantOptions& participant, const YAML::Node& config);
  Status Activate();
  Status Deactivate();
  void Shutdown();

  // Serves until a signal or Stop(); then deactivates and shuts down.
  int Serve();
  void Stop() { dispatcher_.Stop(); }

  const std::string& name() const { return name_; }
  LifecycleState state() const { return lifecycle_.state(); }
  // How the service takes frames (FrameInput) or, for imaging, whether it
  // also publishes them zero-copy: --frame-transport, $SEMVS_FRAME_TRANSPORT,
  // default auto. Set before Configure.
  void set_frame_transport(FrameTransport t) { frame_transport_ = t; }
  FrameTransport frame_transport() const { return frame_transport_; }

 protected:
  // Read and validate options, create DDS entities (participant() is ready).
  virtual Status OnConfigure(const YAML::Node& config) = 0;
  virtual Status OnActivate() { return Status::Ok(); }
  // Make everything safe: stop motion, stop streams. Must not throw.
  virtual void OnDeactivate() {}
  // Release entities (before the participant goes).
  virtual void OnShutdown() {}

  Participant& participant() { return *participant_; }
  Dispatcher& dispatcher() { return dispatcher_; }
  // Publishes an error on the health topic and in the log; the service stays up.
  void ReportError(const std::string& message);
  void ReportOk(const std::string& message = "");
  // Publishes HEALTH_DEGRADED with the reason: the service still serves (a
  // supervisor keeps it as a required service) but something it was asked
  // for failed.
  void ReportDegraded(const std::string& message);
  // A frame that could not be used (malformed, or a zero-copy sample the
  // writer reused while it was read): the frame is dropped, not the service.
  // Logged (the first and every 100th), counted, and HEALTH_DEGRADED with the
  // count and the last reason — published on the first bad frame and then at
  // most once a second, so a flood of bad frames does not flood the health topic.
  void ReportBadFrame(const std::string& why);
  uint64_t bad_frames() const { return bad_frames_; }
  // A fault the service cannot serve through: logs, deactivates, stops Serve().
  void Fault(const std::string& message);

 private:
  void PublishHealth(msg::HealthLevel level, const std::string& message);

  std::string name_;
  Lifecycle lifecycle_;
  std::unique_ptr<Participant> participant_;
  std::unique_ptr<HealthPublisher> health_;
  Dispatcher dispatcher_;
  FrameTransport frame_transport_ = FrameTransport::kAuto;
  bool faulted_ = false;
  uint64_t bad_frames_ = 0;
  std::chrono::steady_clock::time_point bad_frame_reported_{};
};

// Entry point of a service executable.
// `options_help` (the service's OptionTable::Help()) ends `--help`.
int ServiceMain(int argc, char** argv, const std::string& name, const std::string& summary,
                const std::function<std::unique_ptr<ManagedService>()>& make, const std::string& options_help = "");

// Parses "--set a.b=value" overrides into `config` (dotted keys make maps).
void ApplyOverride(YAML::Node& config, const std::string& assignment);

}  // namespace semvs::dds
