// `semvs bench transport --lab`: the two-host case on one machine. Two
// network namespaces made here (never the host's interfaces: the veth pair
// is created inside the first namespace with its peer end placed straight
// into the second), private addresses, a Fast DDS discovery server on host
// A, semvs peers with the semvs_lab profile (subscriber on A, publisher on
// B), and Cyclone's ddsperf pong on A / ping on B over the same link.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <csignal>
#include <filesystem>
#include <sstream>
#include <thread>

#include "bench_transport.h"
#include "semvs/common/process.h"

namespace semvs::cli::bench {
namespace {

using namespace std::chrono_literals;
constexpr char kIp[] = "/usr/sbin/ip";
constexpr char kFastdds[] = "/usr/bin/fastdds";
constexpr char kDdsperf[] = "/usr/bin/ddsperf";
constexpr int kDiscoveryPort = 11811;

// Runs a short command to its end; its exit code (-1 on timeout).
int RunCommand(const std::string& exe, const std::vector<std::string>& args, const std::string& log,
               std::string* output = nullptr) {
  Process p("cmd", exe, args, {}, log);
  const int rc = p.Wait(10s);
  if (output) *output = ReadFile(log);
  return rc;
}

// Two namespaces joined by a veth pair; everything in them ends with it.
class LabNet {
 public:
  LabNet(std::string dir, int mtu) : dir_(std::move(dir)), mtu_(mtu) {
    const int id = static_cast<int>(getpid() % 100000);
    a_ = "semvs-bench-a-" + std::to_string(id);
    b_ = "semvs-bench-b-" + std::to_string(id);
    const int net = id % 200 + 20;
    ip_a_ = "10.252." + std::to_string(net) + ".1";
    ip_b_ = "10.252." + std::to_string(net) + ".2";
  }
  ~LabNet() {
    for (const std::string& ns : {a_, b_}) {
      if (!made_) break;
      std::string pids;
      RunCommand(kIp, {"netns", "pids", ns}, dir_ + "/netns-pids.log", &pids);
      std::istringstream in(pids);
      for (long pid; in >> pid;) ::kill(static_cast<pid_t>(pid), SIGKILL);  // only ours live there
      RunCommand(kIp, {"netns", "del", ns}, dir_ + "/netns-del.log");
    }
  }
  // Makes the namespaces and the link; false with the reason when the
  // machine does not allow it.
  bool Make(std::string* why) {
    if (geteuid() != 0) return Fail(why, "needs root to create network namespaces");
    if (access(kIp, X_OK) != 0) return Fail(why, "iproute2 (ip) is not installed");
    if (access(kFastdds, X_OK) != 0) return Fail(why, "the fastdds CLI (fastdds-tools) is not installed");
    std::string err;
    if (RunCommand(kIp, {"netns", "add", a_}, dir_ + "/ns.log", &err) != 0)
      return Fail(why, "cannot create a network namespace: " + err);
    made_ = true;
    const std::string va = "veth-sb" + std::to_string(getpid() % 100000) + "a";
    const std::string vb = "veth-sb" + std::to_string(getpid() % 100000) + "b";
    const std::vector<std::vector<std::string>> steps{
        {"netns", "add", b_},
        {"-n", a_, "link", "add", va, "type", "veth", "peer", "name", vb, "netns", b_},
        {"-n", a_, "addr", "add", ip_a_ + "/24", "dev", va},
        {"-n", b_, "addr", "add", ip_b_ + "/24", "dev", vb},
        {"-n", a_, "link", "set", "lo", "up"},
        {"-n", b_, "link", "set", "lo", "up"},
        {"-n", a_, "link", "set", va, "mtu", std::to_string(mtu_)},
        {"-n", b_, "link", "set", vb, "mtu", std::to_string(mtu_)},
        {"-n", a_, "link", "set", va, "up"},
        {"-n", b_, "link", "set", vb, "up"}};
    for (const auto& s : steps) {
      if (RunCommand(kIp, s, dir_ + "/ns.log", &err) != 0) return Fail(why, "ip " + s[2] + " failed: " + err);
    }
    return true;
  }
  std::vector<std::string> In(const std::string& ns, const std::vector<std::string>& cmd) const {
    std::vector<std::string> v{kIp, "netns", "exec", ns};
    v.insert(v.end(), cmd.begin(), cmd.end());
    return v;
  }
  const std::string& a() const { return a_; }
  const std::string& b() const { return b_; }
  const std::string& ip_a() const { return ip_a_; }
  const std::string& ip_b() const { return ip_b_; }

 private:
  static bool Fail(std::string* why, const std::string& w) {
    *why = w;
    return false;
  }
  std::string dir_, a_, b_, ip_a_, ip_b_;
  int mtu_;
  bool made_ = false;
};

std::string CycloneUri(const std::string& self_ip, const std::string& peer_ip) {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"" + self_ip +
         "\"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto"
         "</ParticipantIndex><Peers><Peer address=\"" +
         peer_ip + "\"/></Peers></Discovery></Domain></CycloneDDS>";
}

nlohmann::json RunLabDdsperf(const LabNet& net, const Size& s, double seconds, int domain, const std::string& dir) {
  if (access(kDdsperf, X_OK) != 0) return {};
  const std::string bytes = std::to_string(s.w * s.h);
  const auto pong_cmd = net.In(net.a(), {kDdsperf, "-i", std::to_string(domain), "-D",
                                         std::to_string(static_cast<int>(seconds + 4)), "pong"});
  const auto ping_cmd = net.In(net.b(), {kDdsperf, "-i", std::to_string(domain), "-D",
                                         std::to_string(static_cast<int>(seconds + 2)), "ping", "30Hz", "size", bytes});
  Process pong("ddsperf-pong", pong_cmd.front(), {pong_cmd.begin() + 1, pong_cmd.end()},
               {{"CYCLONEDDS_URI", CycloneUri(net.ip_a(), net.ip_b())}}, dir + "/lab-ddsperf-pong.log");
  Process ping("ddsperf-ping", ping_cmd.front(), {ping_cmd.begin() + 1, ping_cmd.end()},
               {{"CYCLONEDDS_URI", CycloneUri(net.ip_b(), net.ip_a())}}, dir + "/lab-ddsperf-ping.log");
  ping.Wait(std::chrono::milliseconds(static_cast<int64_t>((seconds + 20) * 1000)));
  pong.Stop(2000ms);
  nlohmann::json d = ParseDdsperfPing(ReadFile(ping.log_path()), s);
  if (!d.is_null()) d["transport"] = "udp-lab";
  return d;
}

nlohmann::json RunLabRow(const LabNet& net, const std::string& self, const Size& s, double seconds, double rate_hz,
                         int domain, const std::string& dir) {
  const int count = static_cast<int>(seconds * rate_hz);
  const std::vector<std::string> common{"--profile", "semvs_lab", "--width", std::to_string(s.w),
                                        "--height", std::to_string(s.h), "--count", std::to_string(count),
                                        "--domain", std::to_string(domain), "--rate-hz", std::to_string(rate_hz)};
  PairSpec spec;
  spec.tag = "lab-" + SizeName(s);
  spec.seconds = seconds;
  spec.env = {{"ROS_DISCOVERY_SERVER", net.ip_a() + ":" + std::to_string(kDiscoveryPort)}};
  std::vector<std::string> sub{self, "bench", "transport-peer", "sub"}, pub{self, "bench", "transport-peer", "pub"};
  sub.insert(sub.end(), common.begin(), common.end());
  pub.insert(pub.end(), common.begin(), common.end());
  spec.sub_cmd = net.In(net.a(), sub);
  spec.pub_cmd = net.In(net.b(), pub);
  const nlohmann::json j = RunPair(spec, dir);
  return MakeRow(s, "udp-lab", rate_hz, seconds, j["pub"], j["sub"]);
}

}  // namespace

int RunLabBench(const LabOptions& o, const std::string& self, nlohmann::json* out, std::string* why) {
  const std::string dir = "/tmp/semvs-bench-transport-lab-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  struct Case {
    Size size;
    double rate_hz;
  };
  std::vector<Case> cases{{{512, 512}, 30}, {{1024, 768}, 30}, {{2048, 2048}, 10}};
  if (o.smoke) cases = {{{1024, 768}, 30}};
  if (!o.cases.empty()) cases.clear();
  for (const std::string& c : o.cases) {
    Case k{};
    if (std::sscanf(c.c_str(), "%dx%d@%lf", &k.size.w, &k.size.h, &k.rate_hz) != 3 || k.size.w < 1 || k.size.h < 1 ||
        k.size.w > 4096 || k.size.h > 4096 || !(k.rate_hz > 0 && k.rate_hz <= 100)) {
      *why = "--case must read WxH@HZ (1..4096 px, (0, 100] Hz), got '" + c + "'";
      return 2;
    }
    cases.push_back(k);
  }
  if (o.mtu < 1280 || o.mtu > 65535) {
    *why = "--mtu must be in [1280, 65535], got " + std::to_string(o.mtu);
    return 2;
  }
  LabNet net(dir, o.mtu);
  if (!net.Make(why)) return 77;
  const auto server_cmd = net.In(net.a(), {kFastdds, "discovery", "-i", "0", "-l", net.ip_a(), "-p",
                                           std::to_string(kDiscoveryPort)});
  Process server("discovery-server", server_cmd.front(), {server_cmd.begin() + 1, server_cmd.end()}, {},
                 dir + "/discovery-server.log");
  // Peers started before the server listens can stay undiscovered past the
  // publisher's 20 s match wait (the first row failed that way): wait for
  // the server's banner, a condition polled with a deadline.
  const auto server_deadline = std::chrono::steady_clock::now() + 15s;
  while (ReadFile(server.log_path()).find("Server is running") == std::string::npos) {
    if (std::chrono::steady_clock::now() > server_deadline) {
      *why = "the discovery server did not start (see " + server.log_path() + ")";
      return 1;
    }
    std::this_thread::sleep_for(50ms);  // polling the log for the banner, bounded above
  }
  const int domain = 200 + getpid() % 30;
  (*out)["lab"] = {{"namespaces", {net.a(), net.b()}},
                   {"addresses", {net.ip_a(), net.ip_b()}},
                   {"link", "veth, MTU " + std::to_string(o.mtu)},
                   {"mtu", o.mtu},
                   {"discovery_server", net.ip_a() + ":" + std::to_string(kDiscoveryPort)},
                   {"profile", "semvs_lab"},
                   {"log_dir", dir}};
  for (const Case& c : cases) {
    (*out)["results"].push_back(RunLabRow(net, self, c.size, o.seconds, c.rate_hz, domain, dir));
    if (!o.no_ddsperf) {
      nlohmann::json d = RunLabDdsperf(net, c.size, o.seconds + 1, domain + 1, dir);
      if (!d.is_null()) (*out)["ddsperf"].push_back(d);
    }
  }
  server.Stop(2000ms);
  return 0;
}

}  // namespace semvs::cli::bench
