#include "bench_transport_secure.h"

#include "semvs/security/pki.h"

namespace semvs::cli {

std::vector<TransportVariant> TransportVariants(bool secure, const std::string& work_dir) {
  // SEMVS_SECURITY="" keeps the unsecured rows unsecured even when the caller
  // runs with a security directory in its environment.
  std::vector<TransportVariant> v{{"shm", "semvs_shm_only", false, {{"SEMVS_SECURITY", ""}}},
                                  {"udp", "semvs_udp_only", false, {{"SEMVS_SECURITY", ""}}}};
  if (!secure) return v;
  security::InitOptions o;
  o.dir = work_dir + "/security";
  o.identities = {"bench"};
  security::Init(o);
  const std::map<std::string, std::string> env{{"SEMVS_SECURITY", o.dir}, {"SEMVS_IDENTITY", "bench"}};
  v.push_back({"shm", "semvs_shm_only", true, env});
  v.push_back({"udp", "semvs_udp_only", true, env});
  return v;
}

}  // namespace semvs::cli
