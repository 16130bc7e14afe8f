#include "netns_link.h"

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "semvs/common/process.h"

namespace semvs::bench_faults {
namespace {

using namespace std::chrono_literals;
constexpr char kIp[] = "/usr/sbin/ip";

// Runs `ip args` to its end (10 s at most); its exit code, its output in `out`.
int RunIp(const std::vector<std::string>& args, const std::string& log, std::string* out) {
  Process p("ip", kIp, args, {}, log);
  const int rc = p.Wait(10s);
  if (out) {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    *out = ss.str();
  }
  return rc;
}

}  // namespace

bool OnlyLoopbackHere() {
  std::string out;
  const std::string log = "/tmp/semvs-bench-faults-links-" + std::to_string(getpid()) + ".log";
  if (access(kIp, X_OK) != 0 || RunIp({"-o", "link", "show"}, log, &out) != 0) return false;
  unlink(log.c_str());
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    // "1: lo: <LOOPBACK,...>": the name is the second field.
    const auto a = line.find(": ");
    const auto b = line.find_first_of(":@", a + 2);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string name = line.substr(a + 2, b - a - 2);
    if (name != "lo" && name.rfind("veth-sf", 0) != 0) return false;
  }
  return true;
}

NetnsLink::NetnsLink(std::string tag, std::string log_dir) : tag_(std::move(tag)), log_dir_(std::move(log_dir)) {
  const int id = static_cast<int>(getpid() % 100000);
  ns_ = "semvs-fault-" + tag_ + "-" + std::to_string(id);
  near_dev_ = "veth-sf" + std::to_string(id) + "a";
  far_dev_ = "veth-sf" + std::to_string(id) + "b";
  const std::string net = "10.253." + std::to_string(id % 250 + 1);
  near_ip_ = net + ".1";
  far_ip_ = net + ".2";
}

NetnsLink::~NetnsLink() {
  if (!made_) return;
  std::string pids;
  RunIp({"netns", "pids", ns_}, log_dir_ + "/netns-pids.log", &pids);
  std::istringstream in(pids);
  for (long pid; in >> pid;) {
    ::kill(static_cast<pid_t>(pid), SIGCONT);  // only this bench's processes live there
    ::kill(static_cast<pid_t>(pid), SIGKILL);
  }
  RunIp({"link", "del", near_dev_}, log_dir_ + "/netns-del.log", nullptr);
  RunIp({"netns", "del", ns_}, log_dir_ + "/netns-del.log", nullptr);
}

bool NetnsLink::Ip(const std::vector<std::string>& args, std::string* why) {
  std::string out;
  if (RunIp(args, log_dir_ + "/netns.log", &out) == 0) return true;
  std::string cmd = "ip";
  for (const auto& a : args) cmd += " " + a;
  *why = cmd + " failed: " + out;
  return false;
}

bool NetnsLink::Make(std::string* why) {
  if (geteuid() != 0) {
    *why = "needs root to create a network namespace";
    return false;
  }
  if (access(kIp, X_OK) != 0) {
    *why = "iproute2 (/usr/sbin/ip) is not installed";
    return false;
  }
  if (!OnlyLoopbackHere()) {
    *why = "refusing to add a veth link outside a loopback-only namespace (run under unshare -n)";
    return false;
  }
  if (!Ip({"netns", "add", ns_}, why)) return false;
  made_ = true;
  const std::vector<std::vector<std::string>> steps{
      {"link", "add", near_dev_, "type", "veth", "peer", "name", far_dev_, "netns", ns_},
      {"addr", "add", near_ip_ + "/24", "dev", near_dev_},
      {"-n", ns_, "addr", "add", far_ip_ + "/24", "dev", far_dev_},
      {"link", "set", "lo", "up"},
      {"-n", ns_, "link", "set", "lo", "up"},
      {"link", "set", near_dev_, "up"},
      {"-n", ns_, "link", "set", far_dev_, "up"}};
  for (const auto& s : steps)
    if (!Ip(s, why)) return false;
  return WaitCarrier(why);
}

// Fast DDS leaves out a whitelisted interface without carrier: a process
// started (or a link healed) before both ends are LOWER_UP would not use it.
bool NetnsLink::WaitCarrier(std::string* why) {
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  std::string near, far;
  while (std::chrono::steady_clock::now() < deadline) {
    RunIp({"-o", "link", "show", near_dev_}, log_dir_ + "/netns-link.log", &near);
    RunIp({"-n", ns_, "-o", "link", "show", far_dev_}, log_dir_ + "/netns-link.log", &far);
    if (near.find("LOWER_UP") != std::string::npos && far.find("LOWER_UP") != std::string::npos) return true;
    std::this_thread::sleep_for(50ms);  // polling the link state: no event to wait on here
  }
  *why = "the veth link has no carrier 10 s after it was set up";
  return false;
}

bool NetnsLink::SetFarLink(bool up, std::string* why) {
  if (!Ip({"-n", ns_, "link", "set", far_dev_, up ? "up" : "down"}, why)) return false;
  return !up || WaitCarrier(why);
}

std::vector<std::string> NetnsLink::InFar(const std::vector<std::string>& cmd) const {
  std::vector<std::string> v{kIp, "netns", "exec", ns_};
  v.insert(v.end(), cmd.begin(), cmd.end());
  return v;
}

namespace {

// A UDP transport on one address only (the whitelist keeps Fast DDS off
// loopback, where the two namespaces' ports would collide).
std::string Transport(const std::string& id, const std::string& ip) {
  return "      <transport_descriptor>\n        <transport_id>" + id +
         "</transport_id>\n        <type>UDPv4</type>\n"
         "        <sendBufferSize>4194304</sendBufferSize>\n        <receiveBufferSize>4194304</receiveBufferSize>\n"
         "        <maxInitialPeersRange>40</maxInitialPeersRange>\n"
         "        <interfaceWhiteList><address>" + ip + "</address></interfaceWhiteList>\n"
         "      </transport_descriptor>\n";
}

std::string Participant(const std::string& profile, const std::string& transport, const std::string& near_ip,
                        const std::string& far_ip) {
  return "    <participant profile_name=\"" + profile + "\">\n      <rtps>\n        <userTransports><transport_id>" +
         transport + "</transport_id></userTransports>\n"
         "        <useBuiltinTransports>false</useBuiltinTransports>\n        <builtin>\n          <discovery_config>\n"
         "            <leaseDuration><sec>10</sec></leaseDuration>\n"
         "            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>\n          </discovery_config>\n"
         "          <initialPeersList>\n            <locator><udpv4><address>" + near_ip +
         "</address></udpv4></locator>\n            <locator><udpv4><address>" + far_ip +
         "</address></udpv4></locator>\n          </initialPeersList>\n        </builtin>\n      </rtps>\n"
         "    </participant>\n";
}

}  // namespace

bool WriteNetnsQosFile(const std::string& repo_qos, const std::string& path, const std::string& near_ip,
                       const std::string& far_ip, std::string* why) {
  std::ifstream in(repo_qos);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string xml = ss.str();
  const auto t = xml.find("    </transport_descriptors>");
  const auto p = xml.find("    <participant ");
  if (t == std::string::npos || p == std::string::npos || p < t) {
    *why = repo_qos + ": no <transport_descriptors> block or participant profile to extend";
    return false;
  }
  xml.insert(p, "    <!-- semvs bench faults: the partition rig (tools/bench_faults/netns_link.h). -->\n" +
                    Participant(kNetnsNearProfile, "semvs_udp_bench_near", near_ip, far_ip) +
                    Participant(kNetnsFarProfile, "semvs_udp_bench_far", near_ip, far_ip));
  xml.insert(t, Transport("semvs_udp_bench_near", near_ip) + Transport("semvs_udp_bench_far", far_ip));
  std::ofstream out(path);
  out << xml;
  if (!out) {
    *why = "cannot write " + path;
    return false;
  }
  return true;
}

}  // namespace semvs::bench_faults
