#include "semvs/dds/service.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "semvs/common/check.h"
#include "semvs/common/log.h"
#include "semvs/common/shm_clean.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/signals.h"

namespace semvs::dds {

namespace {
msg::LifecycleState ToMsg(LifecycleState s) {
  switch (s) {
    case LifecycleState::kUnconfigured: return msg::LIFECYCLE_UNCONFIGURED;
    case LifecycleState::kInactive: return msg::LIFECYCLE_INACTIVE;
    case LifecycleState::kActive: return msg::LIFECYCLE_ACTIVE;
    case LifecycleState::kFinalized: return msg::LIFECYCLE_FINALIZED;
  }
  return msg::LIFECYCLE_UNCONFIGURED;
}

template <typename Fn>
Status Guarded(const char* what, Fn&& fn) {
  try {
    return fn();
  } catch (const InputError& e) {
    return InvalidInput(e.what());
  } catch (const std::exception& e) {
    return Failed(std::string(what) + ": " + e.what());
  }
}
}  // namespace

ManagedService::ManagedService(std::string name) : name_(std::move(name)) {
  dispatcher_.SetErrorHandler([this](const std::string& where, const std::string& what) {
    ReportError(where + ": " + what);
  });
}

ManagedService::~ManagedService() = default;

void ManagedService::PublishHealth(msg::HealthLevel level, const std::string& message) {
  if (health_) health_->Publish(ToMsg(lifecycle_.state()), level, message);
}

void ManagedService::ReportError(const std::string& message) {
  spdlog::error("{}", message);
  PublishHealth(msg::HEALTH_ERROR, message);
}

void ManagedService::ReportOk(const std::string& message) { PublishHealth(msg::HEALTH_OK, message); }

void ManagedService::ReportDegraded(const std::string& message) {
  spdlog::warn("{}", message);
  PublishHealth(msg::HEALTH_DEGRADED, message);
}

void ManagedService::ReportBadFrame(const std::string& why) {
  ++bad_frames_;
  if (bad_frames_ == 1 || bad_frames_ % 100 == 0) spdlog::warn("frame dropped ({} so far): {}", bad_frames_, why);
  const auto now = std::chrono::steady_clock::now();
  if (bad_frames_ > 1 && now - bad_frame_reported_ < std::chrono::seconds(1)) return;
  bad_frame_reported_ = now;
  PublishHealth(msg::HEALTH_DEGRADED, std::to_string(bad_frames_) + " frame(s) dropped; the last: " + why);
}

void ManagedService::Fault(const std::string& message) {
  spdlog::critical("fault: {}", message);
  faulted_ = true;
  PublishHealth(msg::HEALTH_ERROR, "fault: " + message);
  dispatcher_.Stop();
}

Status ManagedService::Configure(const ParticipantOptions& participant, const YAML::Node& config) {
  return lifecycle_.Apply(Transition::kConfigure, [&] {
    return Guarded("configure", [&]() -> Status {
      participant_ = std::make_unique<Participant>(participant);
      health_ = std::make_unique<HealthPublisher>(*participant_, name_);
      PublishHealth(msg::HEALTH_STARTING, "configuring");
      Status s = OnConfigure(config);
      if (!s.ok()) PublishHealth(msg::HEALTH_ERROR, s.message());
      return s;
    });
  });
}

Status ManagedService::Activate() {
  Status s = lifecycle_.Apply(Transition::kActivate, [&] { return Guarded("activate", [&] { return OnActivate(); }); });
  if (s.ok()) PublishHealth(msg::HEALTH_OK, "");
  else PublishHealth(msg::HEALTH_ERROR, s.message());
  return s;
}

Status ManagedService::Deactivate() {
  Status s = lifecycle_.Apply(Transition::kDeactivate, [&] {
    OnDeactivate();
    return Status::Ok();
  });
  if (s.ok()) PublishHealth(msg::HEALTH_STOPPING, "deactivated");
  return s;
}

void ManagedService::Shutdown() {
  if (lifecycle_.state() == LifecycleState::kActive) Deactivate();
  if (lifecycle_.state() == LifecycleState::kFinalized) return;
  (void)lifecycle_.Apply(Transition::kShutdown, [&] {
    PublishHealth(msg::HEALTH_STOPPING, "shutting down");
    try {
      OnShutdown();
    } catch (const std::exception& e) {
      spdlog::error("shutdown: {}", e.what());
    }
    return Status::Ok();
  });
  health_.reset();
  participant_.reset();
}

int ManagedService::Serve() {
  spdlog::info("{} active", name_);
  dispatcher_.Run();
  spdlog::info("{} stopping{}", name_, faulted_ ? " after a fault" : "");
  Shutdown();
  return faulted_ ? kExitFault : kExitOk;
}

void ApplyOverride(YAML::Node& config, const std::string& assignment) {
  const auto eq = assignment.find('=');
  SEMVS_THROW_UNLESS(eq != std::string::npos && eq > 0, "--set expects key=value, got '" << assignment << "'");
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const auto dot = key.find('.', start);
    parts.push_back(key.substr(start, dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  // Walk by value: yaml-cpp nodes are handles, so assignment goes through.
  std::vector<YAML::Node> chain{config};
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (!next.IsMap()) chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
    chain.push_back(chain.back()[parts[i]]);
  }
  chain.back()[parts.back()] = YAML::Load(value);
}

int ServiceMain(int argc, char** argv, const std::string& name, const std::string& summary,
                const std::function<std::unique_ptr<ManagedService>()>& make, const std::string& options_help) {
  CLI::App app{summary, "semvs-" + name};
  if (!options_help.empty()) app.footer("\n" + options_help);
  std::string config_path;
  std::string profile = "semvs_loopback";
  std::string log_level = "info";
  std::vector<std::string> overrides;
  int domain = -1;
  std::string security_dir = DefaultSecurityDir();
  std::string identity = name;
  const char* env_transport = std::getenv("SEMVS_FRAME_TRANSPORT");
  // Default copy: Fast DDS 2.9.1 can crash a reader holding data-sharing
  // samples when the writer's process exits (docs/topics.md), so zero-copy is
  // opt-in (`auto` or `zero-copy`) until that is handled.
  std::string frame_transport = env_transport && *env_transport ? env_transport : "copy";
  app.add_option("--config", config_path, "YAML options file (see docs/" + name + ".md)")->check(CLI::ExistingFile);
  app.add_option("--domain", domain, "DDS domain id (default: $SEMVS_DOMAIN or 0)")->check(CLI::Range(0, 232));
  app.add_option("--profile", profile, "participant profile in deploy/qos/semvs_qos.xml")->capture_default_str();
  app.add_option("--set", overrides, "override an option: key=value (repeatable, dotted keys)");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--security", security_dir,
                 "DDS-Security directory from `semvs security init` (default $SEMVS_SECURITY; docs/security.md)");
  app.add_option("--identity", identity, "identity in the security directory (default: the service's name)")
      ->capture_default_str();
  app.add_option("--frame-transport", frame_transport,
                 "frames: auto (zero-copy on this host, else copying), zero-copy or copy (default: "
                 "$SEMVS_FRAME_TRANSPORT or copy)")
      ->capture_default_str();
  std::unique_ptr<ManagedService> service;
  try {
    service = make();
    service->AddCliOptions(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semvs-%s: %s\n", name.c_str(), e.what());
    return kExitUsage;
  }
  InitLogging(name, log_level);
  InstallTerminationHandlers();
  // A crashed predecessor's SHM segments (kill -9 leaves 32 MiB each) go now.
  if (const auto shm = CleanStaleFastDdsShm(); !shm.removed.empty())
    spdlog::info("removed {} stale Fast DDS shared-memory files of dead processes", shm.removed.size());
  YAML::Node config(YAML::NodeType::Map);
  ParticipantOptions popts;
  try {
    if (!config_path.empty()) config = LoadYamlFile(config_path);
    if (config.IsNull()) config = YAML::Node(YAML::NodeType::Map);
    for (const auto& o : overrides) ApplyOverride(config, o);
    popts.domain_id = domain >= 0 ? static_cast<uint32_t>(domain) : DefaultDomainId();
    popts.profile = profile;
    popts.name = "semvs-" + name;
    popts.client_lease_s = 0;  // a service keeps the profile's lease (participant.h)
    popts.security_dir = security_dir;
    popts.identity = identity;
    Result<FrameTransport> t = ParseFrameTransport(frame_transport);
    SEMVS_THROW_UNLESS(t.ok(), t.status().message());
    // The zero-copy frames live in a second, shared-memory participant that
    // is not secured yet: with DDS-Security on, frames take the copying
    // (authenticated, encrypted) path only, never an open side door.
    if (!security_dir.empty() && *t != FrameTransport::kCopy) {
      SEMVS_THROW_UNLESS(*t != FrameTransport::kZeroCopy,
                         "--frame-transport zero-copy cannot be combined with --security (not secured yet); use auto or copy");
      t = FrameTransport::kCopy;
    }
    service->set_frame_transport(*t);
  } catch (const std::exception& e) {
    spdlog::error("options: {}", e.what());
    return kExitUsage;
  }
  spdlog::info("starting on domain {} with profile {}{}", popts.domain_id, popts.profile,
               popts.security_dir.empty() ? std::string(", security off")
                                          : ", secured as '" + popts.identity + "' (" + popts.security_dir + ")");
  if (Status s = service->Configure(popts, config); !s.ok()) {
    spdlog::error("configure failed: {}", s.ToString());
    service->Shutdown();
    return s.code() == StatusCode::kInvalidInput ? kExitUsage : kExitConfigure;
  }
  if (Status s = service->Activate(); !s.ok()) {
    spdlog::error("activate failed: {}", s.ToString());
    service->Shutdown();
    return kExitConfigure;
  }
  return service->Serve();
}

}  // namespace semvs::dds
