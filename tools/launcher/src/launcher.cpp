#include "semvs/launcher/launcher.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <deque>

#include "semvs/common/shm_clean.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/signals.h"

namespace semvs::launcher {

using namespace std::chrono_literals;

Deployment LoadDeployment(const std::string& path, const std::string& bin_dir) {
  const YAML::Node root = LoadYamlFile(path);
  RejectUnknownKeys(root, {"profile", "services"}, path);
  Deployment d;
  ReadOpt(root, "profile", &d.profile);
  SEMVS_THROW_UNLESS(root["services"] && root["services"].IsSequence(), path << ": 'services' must be a list");
  for (const auto& n : root["services"]) {
    RejectUnknownKeys(n, {"name", "exec", "args", "start_timeout_s"}, path);
    ServiceSpec s;
    ReadOpt(n, "name", &s.name);
    SEMVS_THROW_UNLESS(!s.name.empty(), path << ": a service has no name");
    for (const auto& o : d.services) SEMVS_THROW_UNLESS(o.name != s.name, path << ": service '" << s.name << "' twice");
    ReadOpt(n, "exec", &s.executable);
    if (s.executable.empty()) s.executable = "semvs-" + s.name;
    if (s.executable.find('/') == std::string::npos) s.executable = bin_dir + "/" + s.executable;
    ReadOpt(n, "args", &s.args);
    ReadOpt(n, "start_timeout_s", &s.start_timeout_s);
    SEMVS_THROW_UNLESS(s.start_timeout_s > 0, path << ": start_timeout_s must be > 0");
    d.services.push_back(std::move(s));
  }
  return d;
}

Deployment Select(const Deployment& d, const std::vector<std::string>& only) {
  if (only.empty()) return d;
  Deployment out{d.profile, {}};
  for (const auto& name : only) {
    bool found = false;
    for (const auto& s : d.services) found = found || s.name == name;
    std::string known;
    for (const auto& s : d.services) known += (known.empty() ? "" : ", ") + s.name;
    SEMVS_THROW_UNLESS(found, "no service '" << name << "' in the deployment (it has: " << known << ")");
  }
  for (const auto& s : d.services)
    for (const auto& name : only)
      if (s.name == name) out.services.push_back(s);
  return out;
}

std::string LogTail(const Process& p, int lines) {
  std::ifstream in(p.log_path());
  std::deque<std::string> tail;
  std::string line;
  while (std::getline(in, line)) {
    tail.push_back(line);
    if (static_cast<int>(tail.size()) > lines) tail.pop_front();
  }
  std::string out;
  for (const auto& l : tail) out += "    " + l + "\n";
  return out;
}

Launcher::Launcher(Deployment deployment, LaunchOptions options)
    : deployment_(std::move(deployment)), options_(std::move(options)) {
  dds::ParticipantOptions o;
  o.domain_id = options_.domain_id;
  o.profile = deployment_.profile;
  o.name = "semvs-launcher";
  participant_ = std::make_unique<dds::Participant>(o);
  health_ = std::make_unique<dds::HealthMonitor>(*participant_);
  std::filesystem::create_directories(options_.log_dir);
}

Launcher::~Launcher() { StopAll(); }

Process* Launcher::Find(const std::string& name) {
  for (auto it = processes_.rbegin(); it != processes_.rend(); ++it)
    if ((*it)->name() == name) return it->get();
  return nullptr;
}

Status Launcher::StartOne(const ServiceSpec& spec) {
  std::vector<std::string> args{"--domain", std::to_string(options_.domain_id), "--profile", deployment_.profile};
  args.insert(args.end(), spec.args.begin(), spec.args.end());
  args.insert(args.end(), options_.extra_args.begin(), options_.extra_args.end());
  if (auto it = options_.service_args.find(spec.name); it != options_.service_args.end())
    args.insert(args.end(), it->second.begin(), it->second.end());
  const std::string log = options_.log_dir + "/" + spec.name + ".log";
  const auto t0 = dds::Clock::now();
  if (options_.verbose) std::fprintf(stderr, "  %-12s starting ...", spec.name.c_str());
  try {
    processes_.push_back(std::make_unique<Process>(
        spec.name, spec.executable, args,
        std::map<std::string, std::string>{{"SEMVS_DOMAIN", std::to_string(options_.domain_id)}}, log));
  } catch (const std::exception& e) {
    if (options_.verbose) std::fprintf(stderr, " cannot start\n");
    return Failed(spec.name + ": " + e.what());
  }
  Process& p = *processes_.back();
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(spec.start_timeout_s * 1000));
  // Wake up regularly to notice a process that died while starting.
  while (!health_->WaitHealthy(spec.name, 200ms)) {
    if (!p.Running()) {
      if (options_.verbose) std::fprintf(stderr, " died (exit code %d)\n", p.exit_code());
      return Failed(spec.name + " exited with code " + std::to_string(p.exit_code()) + " while starting; log " + log +
                    ":\n" + LogTail(p));
    }
    if (dds::Clock::now() - t0 > timeout) {
      if (options_.verbose) std::fprintf(stderr, " not healthy in time\n");
      return Failed(spec.name + " did not report healthy within " + std::to_string(spec.start_timeout_s) +
                    " s; log " + log + ":\n" + LogTail(p));
    }
    if (dds::TerminationRequested()) return Cancelled("interrupted while starting " + spec.name);
  }
  const double s = std::chrono::duration<double>(dds::Clock::now() - t0).count();
  if (options_.verbose) std::fprintf(stderr, " healthy (%.2f s, pid %d)\n", s, static_cast<int>(p.pid()));
  return Status::Ok();
}

Status Launcher::StartAll() {
  if (options_.verbose)
    std::fprintf(stderr, "[semvs] starting %zu service(s) on domain %u (profile %s, logs in %s)\n",
                 deployment_.services.size(), options_.domain_id, deployment_.profile.c_str(),
                 options_.log_dir.c_str());
  const ShmCleanReport shm = CleanStaleFastDdsShm();
  if (options_.verbose && !shm.removed.empty())
    std::fprintf(stderr, "[semvs] removed %zu stale Fast DDS shared-memory files of dead processes\n",
                 shm.removed.size());
  for (const auto& spec : deployment_.services) {
    Status s = StartOne(spec);
    if (!s.ok()) {
      StopAll();
      return s;
    }
  }
  return Status::Ok();
}

Status Launcher::Restart(const std::string& name) {
  for (const auto& spec : deployment_.services)
    if (spec.name == name) return StartOne(spec);
  return InvalidInput("no service '" + name + "' in the deployment");
}

std::optional<std::string> Launcher::FirstDead() {
  for (auto& p : processes_) {
    // Only the newest instance of a name counts (older ones may have been restarted).
    if (Find(p->name()) != p.get()) continue;
    if (!p->Running()) return p->name();
  }
  return std::nullopt;
}

Status Launcher::Watch() {
  while (!dds::TerminationRequested()) {
    if (auto dead = FirstDead()) {
      Process* p = Find(*dead);
      return Failed("service " + *dead + " died (exit code " + std::to_string(p->exit_code()) + "); log " +
                    p->log_path() + ":\n" + LogTail(*p));
    }
    // A dead service also shows as lost liveliness; wait on health changes.
    health_->WaitForChange(200ms);
  }
  return Status::Ok();
}

void Launcher::StopAll() {
  for (auto it = processes_.rbegin(); it != processes_.rend(); ++it) {
    Process& p = **it;
    if (!p.Running()) continue;
    const int code = p.Stop(5000ms);
    if (options_.verbose) std::fprintf(stderr, "  %-12s stopped (exit code %d)\n", p.name().c_str(), code);
  }
}

}  // namespace semvs::launcher
