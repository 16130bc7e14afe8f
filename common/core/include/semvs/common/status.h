#pragma once
// Status and Result<T>: what every core operation returns (cf. Ceres Summary).
// A Result either holds a value (status ok) or an error status with a message.
#include <optional>
#include <string>
#include <utility>

#include "semvs/common/check.h"

namespace semvs {

enum class StatusCode { kOk, kInvalidInput, kRefused, kNotFound, kTimeout, kCancelled, kFailed };

const char* ToString(StatusCode code);

class Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status Ok() { return {}; }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "refused: travel limit x ..." — for logs and CLI output.
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidInput(std::string m) { return {StatusCode::kInvalidInput, std::move(m)}; }
inline Status Refused(std::string m) { return {StatusCode::kRefused, std::move(m)}; }
inline Status Failed(std::string m) { return {StatusCode::kFailed, std::move(m)}; }
inline Status Timeout(std::string m) { return {StatusCode::kTimeout, std::move(m)}; }
inline Status Cancelled(std::string m) { return {StatusCode::kCancelled, std::move(m)}; }

template <typename T>
class Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {  // NOLINT
    SEMVS_DEMAND(!status_.ok(), "a Result built from a status must carry an error");
  }

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  const T& value() const& {
    SEMVS_DEMAND(ok(), "value() of a failed Result: " << status_.ToString());
    return *value_;
  }
  T&& value() && {
    SEMVS_DEMAND(ok(), "value() of a failed Result: " << status_.ToString());
    return std::move(*value_);
  }
  const T* operator->() const { return &value(); }
  const T& operator*() const { return value(); }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace semvs
