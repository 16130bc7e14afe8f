#include "semvs/common/domain_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <string>

namespace semvs {

int ClaimTestDomain(uint32_t* domain) {
  constexpr uint32_t kFirst = 10, kCount = 200;
  const uint32_t start = *domain >= kFirst ? (*domain - kFirst) % kCount : 0;
  for (uint32_t i = 0; i < kCount; ++i) {
    const uint32_t d = kFirst + (start + i) % kCount;
    const std::string path = "/tmp/semvs-test-domain-" + std::to_string(d) + ".lock";
    const int fd = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
      *domain = d;
      return fd;
    }
    ::close(fd);
  }
  return -1;
}

}  // namespace semvs
