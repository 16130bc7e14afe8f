#pragma once
// The partition rig of `semvs bench faults` (docs/reliability.md): one
// service in a network namespace of its own, joined to the namespace the
// bench runs in by a veth pair with private addresses (10.253.N.1 here,
// 10.253.N.2 there). A partition is the far end's link set down (the near
// end's address stays local, so the other services keep talking); heal is
// the link set up again. Nothing is made on the host's network: the bench
// refuses to make the link outside a namespace that has only loopback
// (`semvs bench faults` re-runs itself under `unshare -n` for that).
#include <string>
#include <vector>

namespace semvs::bench_faults {

// True when this process's network namespace holds no interface but lo (and
// links this bench made: veth-sf*).
bool OnlyLoopbackHere();

class NetnsLink {
 public:
  // `tag` names the namespace and the link (unique per bench process).
  NetnsLink(std::string tag, std::string log_dir);
  ~NetnsLink();  // kills what still runs in the namespace, deletes it
  NetnsLink(const NetnsLink&) = delete;
  NetnsLink& operator=(const NetnsLink&) = delete;

  // Makes the namespace and the link; false with the reason when the machine
  // does not allow it (no root, no iproute2, no namespaces).
  bool Make(std::string* why);
  // The far end's link down (partition) or up (heal); false with the reason.
  bool SetFarLink(bool up, std::string* why);

  // `cmd` run inside the far namespace (ip netns exec).
  std::vector<std::string> InFar(const std::vector<std::string>& cmd) const;
  const std::string& near_ip() const { return near_ip_; }
  const std::string& far_ip() const { return far_ip_; }
  const std::string& ns() const { return ns_; }

 private:
  bool Ip(const std::vector<std::string>& args, std::string* why);
  bool WaitCarrier(std::string* why);
  std::string tag_, log_dir_, ns_, near_dev_, far_dev_, near_ip_, far_ip_;
  bool made_ = false;
};

// The QoS library of the repo with two more participant profiles:
// `semvs_bench_near` (UDP on the near address only) for the bench and every
// service in its namespace, `semvs_bench_far` (the far address only) for the
// service behind the link; no SHM (a shared-memory segment would cross the
// partition), unicast discovery through both addresses. Written to `path`;
// returns false with the reason.
bool WriteNetnsQosFile(const std::string& repo_qos, const std::string& path, const std::string& near_ip,
                       const std::string& far_ip, std::string* why);
inline constexpr char kNetnsNearProfile[] = "semvs_bench_near";
inline constexpr char kNetnsFarProfile[] = "semvs_bench_far";

}  // namespace semvs::bench_faults
