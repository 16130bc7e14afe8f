#pragma once
// DDS domains for tests and benches on one host: Fast DDS shared memory is
// shared across network namespaces, so two runs at once must not use the same
// domain. A domain is held by an flock(2) on /tmp/semvs-test-domain-N.lock
// (N in [10, 209]) for as long as the lock's fd is open; a dead holder's lock
// goes with its process.
#include <cstdint>

namespace semvs {

// Claims the first domain nobody holds, trying `*domain` first and then the
// next ones (wrapping within [10, 209]); sets `*domain` and returns the lock's
// fd (keep it open while the domain is used), or -1 when every one is held.
int ClaimTestDomain(uint32_t* domain);

}  // namespace semvs
