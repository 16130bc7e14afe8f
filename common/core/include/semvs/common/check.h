#pragma once
// Three distinct checks (after Drake's THROW_UNLESS / DEMAND / ASSERT):
//  - SEMVS_THROW_UNLESS(cond, msg): bad *user input*; throws semvs::InputError,
//    which adapters turn into an error reply / status. Always on.
//  - SEMVS_DEMAND(cond, msg): an internal invariant; aborts with a message.
//    Always on, also in Release builds.
//  - SEMVS_ASSERT(cond): debug-only sanity check, compiled out with NDEBUG.
#include <sstream>
#include <stdexcept>
#include <string>

namespace semvs {

class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

namespace internal {
[[noreturn]] void Abort(const char* cond, const char* file, int line, const std::string& msg);
[[noreturn]] void ThrowInput(const char* cond, const char* file, int line, const std::string& msg);
}  // namespace internal
}  // namespace semvs

#define SEMVS_THROW_UNLESS(cond, msg)                                        \
  do {                                                                       \
    if (!(cond)) {                                                           \
      std::ostringstream semvs_oss_;                                         \
      semvs_oss_ << msg;                                                     \
      ::semvs::internal::ThrowInput(#cond, __FILE__, __LINE__, semvs_oss_.str()); \
    }                                                                        \
  } while (0)

#define SEMVS_DEMAND(cond, msg)                                              \
  do {                                                                       \
    if (!(cond)) {                                                           \
      std::ostringstream semvs_oss_;                                         \
      semvs_oss_ << msg;                                                     \
      ::semvs::internal::Abort(#cond, __FILE__, __LINE__, semvs_oss_.str()); \
    }                                                                        \
  } while (0)

#ifdef NDEBUG
#define SEMVS_ASSERT(cond) ((void)0)
#else
#define SEMVS_ASSERT(cond) SEMVS_DEMAND(cond, "assertion failed")
#endif
