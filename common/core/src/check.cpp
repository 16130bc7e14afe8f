#include "semvs/common/check.h"

#include <cstdio>
#include <cstdlib>

namespace semvs::internal {

void Abort(const char* cond, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "semvs: invariant failed at %s:%d: (%s) %s\n", file, line, cond, msg.c_str());
  std::fflush(stderr);
  std::abort();
}

void ThrowInput(const char* cond, const char* file, int line, const std::string& msg) {
  (void)cond;
  (void)file;
  (void)line;
  throw InputError(msg);
}

}  // namespace semvs::internal
