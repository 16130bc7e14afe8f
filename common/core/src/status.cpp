#include "semvs/common/status.h"

namespace semvs {

const char* ToString(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidInput: return "invalid input";
    case StatusCode::kRefused: return "refused";
    case StatusCode::kNotFound: return "not found";
    case StatusCode::kTimeout: return "timeout";
    case StatusCode::kCancelled: return "cancelled";
    case StatusCode::kFailed: return "failed";
  }
  return "unknown";
}

std::string Status::ToString() const {
  if (ok()) return "ok";
  return std::string(semvs::ToString(code_)) + ": " + message_;
}

}  // namespace semvs
