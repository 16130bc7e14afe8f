#include "semvs/bridges/gcs_connection.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "semvs/bridges/gcs_protocol.h"

namespace semvs::bridges {
namespace {

using Clock = std::chrono::steady_clock;

int MsLeft(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left < 0 ? 0 : static_cast<int>(left);
}

Clock::time_point After(double s) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

GcsConnection::~GcsConnection() { Close(); }

void GcsConnection::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  connecting_ = false;
}

Status GcsConnection::Fail(const std::string& what) {
  Close();
  return Status(StatusCode::kFailed, what + " (" + peer_ + ")");
}

Status GcsConnection::OpenSocket(const std::string& host, int port) {
  Close();
  peer_ = host + ":" + std::to_string(port);
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const int rc = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (rc != 0 || !res) return Status(StatusCode::kInvalidInput, "cannot resolve " + peer_ + ": " + gai_strerror(rc));
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    ::freeaddrinfo(res);
    return Fail(std::string("socket: ") + std::strerror(errno));
  }
  const int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);  // commands are tiny: no Nagle delay
  const int c = ::connect(fd_, res->ai_addr, res->ai_addrlen);
  const int err = errno;
  ::freeaddrinfo(res);
  if (c == 0) return Status::Ok();
  if (err != EINPROGRESS) return Fail(std::string("connect: ") + std::strerror(err));
  connecting_ = true;
  return Status(StatusCode::kTimeout, "connecting");
}

Status GcsConnection::StartConnect(const std::string& host, int port) {
  const Status s = OpenSocket(host, port);
  return s.code() == StatusCode::kTimeout ? Status::Ok() : s;
}

Status GcsConnection::PollConnect() {
  if (fd_ < 0) return Status(StatusCode::kFailed, "not connecting");
  if (!connecting_) return Status::Ok();
  pollfd p{fd_, POLLOUT, 0};
  const int r = ::poll(&p, 1, 0);
  if (r == 0) return Status(StatusCode::kTimeout, "connecting to " + peer_);
  int err = 0;
  socklen_t len = sizeof err;
  ::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len);
  if (r < 0 || err != 0) return Fail(std::string("connect: ") + std::strerror(r < 0 ? errno : err));
  connecting_ = false;
  return Status::Ok();
}

Status GcsConnection::Connect(const std::string& host, int port, double timeout_s) {
  Status s = OpenSocket(host, port);
  if (s.code() != StatusCode::kTimeout) return s;
  const auto deadline = After(timeout_s);
  while (true) {
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, MsLeft(deadline));
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) return Fail("no connection within " + std::to_string(timeout_s) + " s");
    return PollConnect();
  }
}

Status GcsConnection::Send(const std::string& command) {
  if (!connected()) return Status(StatusCode::kFailed, "not connected to the controller (" + peer_ + ")");
  const std::string line = command.size() == 1 ? command : command + "\n";
  size_t sent = 0;
  while (sent < line.size()) {
    const ssize_t n = ::send(fd_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, 100) <= 0) return Fail("send: controller not accepting data");
      continue;
    }
    if (n <= 0) return Fail(std::string("send: ") + std::strerror(errno));
    sent += static_cast<size_t>(n);
  }
  return Status::Ok();
}

Result<std::string> GcsConnection::Query(const std::string& command, double timeout_s) {
  const Status s = Send(command);
  if (!s.ok()) return s;
  const auto deadline = After(timeout_s);
  std::string reply;
  char buf[512];
  while (!ReplyComplete(reply)) {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, MsLeft(deadline));
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) return Fail("no complete reply to '" + command + "' within " + std::to_string(timeout_s) + " s");
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n == 0) return Fail("controller closed the connection");
    if (n < 0) return Fail(std::string("recv: ") + std::strerror(errno));
    reply.append(buf, static_cast<size_t>(n));
    if (reply.size() > 65536) return Fail("reply to '" + command + "' too long");
  }
  return reply;
}

Result<int> GcsConnection::QueryError(double timeout_s) {
  auto reply = Query("ERR?", timeout_s);
  if (!reply.ok()) return reply.status();
  auto code = ParseInt(*reply);
  if (!code.ok()) return Fail("bad ERR? reply: " + code.status().message());
  return code;
}

}  // namespace semvs::bridges
