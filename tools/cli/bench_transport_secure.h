#pragma once
// The variants `semvs bench transport` measures: SHM and UDP loopback, and
// with --secure the same two with DDS-Security on (PKI-DH, access control,
// AES-GCM payloads; governance as in docs/security.md), in the same run.
#include <map>
#include <string>
#include <vector>

namespace semvs::cli {

struct TransportVariant {
  std::string transport;  // "shm" | "udp"
  std::string profile;    // participant profile of both peers
  bool secure = false;
  std::map<std::string, std::string> env;  // extra environment of both peers
};

// With `secure`, issues the `bench` identity in <work_dir>/security first.
std::vector<TransportVariant> TransportVariants(bool secure, const std::string& work_dir);

}  // namespace semvs::cli
