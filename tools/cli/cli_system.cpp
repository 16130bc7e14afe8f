// `semvs up` and `semvs status`: run a deployment, see who is up.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>

#include "semvs/cli/command.h"
#include "semvs/common/log.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/signals.h"
#include "semvs/launcher/launcher.h"

namespace semvs::cli {
namespace {

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size() && !s.empty()) {
    const auto comma = s.find(',', start);
    out.push_back(s.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

int RunUp(int argc, char** argv) {
  CLI::App app{"start the services of a deployment file as separate processes on this host", "semvs up"};
  std::string deployment = SourceRoot() + "/deploy/local.yaml";
  std::string only;
  std::string log_dir = "semvs-logs";
  int domain = -1;
  app.add_option("--deployment", deployment, "deployment YAML")->capture_default_str()->check(CLI::ExistingFile);
  app.add_option("--only", only, "comma-separated subset of services, e.g. stage,imaging");
  app.add_option("--domain", domain, "DDS domain id (default $SEMVS_DOMAIN or 0)")->check(CLI::Range(0, 232));
  app.add_option("--log-dir", log_dir, "folder for the services' logs")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  launcher::Deployment d = launcher::Select(launcher::LoadDeployment(deployment, BinaryDir()), SplitComma(only));
  if (d.services.empty()) {
    std::fprintf(stderr, "semvs up: no services to start in %s\n", deployment.c_str());
    return 2;
  }
  dds::InstallTerminationHandlers();
  launcher::LaunchOptions o;
  o.domain_id = domain >= 0 ? static_cast<uint32_t>(domain) : dds::DefaultDomainId();
  o.log_dir = log_dir;
  launcher::Launcher l(d, o);
  if (Status s = l.StartAll(); !s.ok()) {
    std::fprintf(stderr, "semvs up: %s\n", s.message().c_str());
    return 1;
  }
  std::fprintf(stderr, "[semvs] all %zu service(s) healthy; Ctrl-C stops them\n", d.services.size());
  Status s = l.Watch();
  l.StopAll();
  if (!s.ok()) {
    std::fprintf(stderr, "semvs up: %s\n", s.message().c_str());
    return 1;
  }
  return 0;
}

int RunStatus(int argc, char** argv) {
  CLI::App app{"list the services seen on the domain with their health", "semvs status"};
  bool json = false;
  int domain = -1;
  int listen_ms = 1500;
  std::string profile = "semvs_loopback";
  app.add_flag("--json", json, "machine-readable output");
  app.add_option("--domain", domain, "DDS domain id (default $SEMVS_DOMAIN or 0)")->check(CLI::Range(0, 232));
  app.add_option("--profile", profile, "participant profile")->capture_default_str();
  app.add_option("--listen-ms", listen_ms, "how long to listen for services (discovery window)")
      ->capture_default_str()->check(CLI::Range(100, 60000));
  CLI11_PARSE(app, argc, argv);
  InitLogging("status", "warn");  // the monitor's warnings (ignored health) go to stderr, never into --json

  dds::ParticipantOptions po;
  po.domain_id = domain >= 0 ? static_cast<uint32_t>(domain) : dds::DefaultDomainId();
  po.profile = profile;
  po.name = "semvs-status";
  dds::Participant p(po);
  dds::HealthMonitor monitor(p);
  // Health is transient local: every live service's last word arrives once
  // discovery completes. Collect for the discovery window.
  const auto end = dds::Clock::now() + std::chrono::milliseconds(listen_ms);
  while (dds::Clock::now() < end)
    monitor.WaitForChange(std::chrono::duration_cast<std::chrono::milliseconds>(end - dds::Clock::now()));
  const auto snap = monitor.Snapshot();
  if (json) {
    nlohmann::json out;
    out["domain"] = po.domain_id;
    out["services"] = nlohmann::json::array();
    for (const auto& [name, h] : snap)
      out["services"].push_back({{"name", name},
                                 {"alive", h.alive},
                                 {"lifecycle", dds::ToString(h.last.lifecycle())},
                                 {"health", dds::ToString(h.last.level())},
                                 {"message", h.last.message()},
                                 {"pid", h.last.pid()},
                                 {"host", h.last.host().to_string()},
                                 {"writer", h.writer},
                                 {"ignored", h.ignored},
                                 {"refused", h.refused}});
    // Health samples from participants that may not speak for the service they name (health.h).
    out["ignored_health_samples"] = monitor.ignored_samples();
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::printf("domain %u: %zu service(s)\n", po.domain_id, snap.size());
    std::printf("  %-12s %-6s %-12s %-9s %-8s %s\n", "service", "alive", "lifecycle", "health", "pid", "message");
    for (const auto& [name, h] : snap)
      std::printf("  %-12s %-6s %-12s %-9s %-8u %s\n", name.c_str(), h.alive ? "yes" : "no",
                  dds::ToString(h.last.lifecycle()), dds::ToString(h.last.level()), h.last.pid(),
                  h.last.message().c_str());
    if (const uint64_t n = monitor.ignored_samples(); n > 0)
      std::printf("  %llu health sample(s) ignored from participants that may not speak for the service they name\n",
                  static_cast<unsigned long long>(n));
  }
  return 0;
}

SEMVS_CLI_COMMAND("up", "start the services of a deployment (deploy/local.yaml) and watch them", RunUp);
SEMVS_CLI_COMMAND("status", "list the services on the domain with their health", RunStatus);

}  // namespace
}  // namespace semvs::cli
