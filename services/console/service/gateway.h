#pragma once
// The console's network side: one websocketpp (standalone asio) server on one
// port speaking foxglove.websocket.v1 on WebSocket upgrades and serving the
// console page and run reports on plain HTTP requests. All connection state
// lives on the gateway's own io thread; Publish / Send* are thread-safe (they
// post to it), so DDS callbacks never block on a client.
//
// Access: a connection presenting ?token=<token> may call services; one
// without it is refused at the handshake (HTTP 401) unless view_without_token,
// then it may only subscribe. Per-client backpressure follows delivery.h.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "semvs/common/status.h"
#include "semvs/console/delivery.h"
#include "semvs/console/protocol.h"

namespace semvs::console {

struct HttpReply {
  int status = 404;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body = "not found\n";
};

struct GatewayOptions {
  std::string bind = "127.0.0.1";
  uint16_t port = 8765;             // 0: any free port (see Gateway::port())
  std::string token;                // required for commands; never empty
  bool view_without_token = false;
  size_t max_clients = 16;
  Limits limits;
  DeliveryLimits delivery;
  std::string server_name = "semvs-console";
};

struct GatewayStats {
  int clients = 0;
  uint64_t messages_sent = 0;
  uint64_t frames_sent = 0;
  uint64_t replaced = 0;          // a held message replaced by a newer one (slow client)
  uint64_t refused = 0;           // client messages refused with a status error
};

class Gateway {
 public:
  // Called on the io thread for each accepted service call; answer with
  // SendServiceResponse / SendServiceFailure (from any thread).
  using CallHandler = std::function<void(uint64_t client, const Service& service, const ServiceCall& call)>;
  // Called on the io thread for plain HTTP GETs; `authorized` = token presented.
  using HttpHandler = std::function<HttpReply(const std::string& target, bool authorized)>;

  // Called on the io thread when a client subscribes to a channel (the
  // adapter may publish that channel's latest view at once).
  using SubscribeHandler = std::function<void(uint32_t channel_id)>;

  Gateway(GatewayOptions options, std::vector<Channel> channels, std::vector<Service> services,
          CallHandler on_call, HttpHandler on_http, SubscribeHandler on_subscribe);
  ~Gateway();
  Gateway(const Gateway&) = delete;
  Gateway& operator=(const Gateway&) = delete;

  // Binds and starts serving on the io thread. InvalidInput for a bad
  // address, kFailed when the port cannot be bound.
  Status Start();
  void Stop();
  uint16_t port() const { return bound_port_; }

  // Delivers `payload` to every subscriber of `channel_id`; keeps it as the
  // channel's latest under `cache_key` (sent to new subscribers).
  void Publish(uint32_t channel_id, uint64_t receive_time_ns, std::shared_ptr<const std::string> payload,
               const std::string& cache_key = "");
  void SendServiceResponse(uint64_t client, uint32_t service_id, uint32_t call_id, std::string payload);
  void SendServiceFailure(uint64_t client, uint32_t service_id, uint32_t call_id, std::string message);

  // Subscribers of a channel right now (any thread): lets the adapter skip
  // encoding what nobody watches.
  int subscribers(uint32_t channel_id) const;
  GatewayStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  uint16_t bound_port_ = 0;
};

}  // namespace semvs::console
