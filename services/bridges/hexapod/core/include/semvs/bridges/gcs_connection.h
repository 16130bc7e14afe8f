#pragma once
// One TCP connection to a GCS controller (port 50000 on PI's hexapod
// controllers). Blocking calls with explicit timeouts; not thread-safe (the
// bridge calls it from the service's one thread).
//
// Failure model: any I/O error, end of stream, malformed framing or a reply
// later than its timeout closes the connection and returns an error; the
// caller treats that as a lost link (a late reply must not be read as the
// answer to the next query). Reconnection is the caller's choice, done
// without blocking through StartConnect() / PollConnect().
#include <string>

#include "semvs/common/status.h"

namespace semvs::bridges {

class GcsConnection {
 public:
  GcsConnection() = default;
  ~GcsConnection();
  GcsConnection(const GcsConnection&) = delete;
  GcsConnection& operator=(const GcsConnection&) = delete;

  // Blocking connect within timeout_s (host: a name or a numeric address).
  Status Connect(const std::string& host, int port, double timeout_s);
  // Non-blocking connect: starts it; PollConnect() then reports ok once
  // connected, kTimeout while still under way, any other error on failure.
  Status StartConnect(const std::string& host, int port);
  Status PollConnect();

  bool connected() const { return fd_ >= 0 && !connecting_; }
  void Close();

  // Sends one command (LF appended unless it is a single-character command).
  Status Send(const std::string& command);
  // Sends a query and returns its complete reply (with the final LF).
  Result<std::string> Query(const std::string& command, double timeout_s);
  // `ERR?`: the controller's last error code (and clears it).
  Result<int> QueryError(double timeout_s);

  const std::string& peer() const { return peer_; }

 private:
  Status Fail(const std::string& what);
  Status OpenSocket(const std::string& host, int port);

  int fd_ = -1;
  bool connecting_ = false;
  std::string peer_;
};

}  // namespace semvs::bridges
