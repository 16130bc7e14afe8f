#include "service/gateway.h"

#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

namespace semvs::console {
namespace {

using WsServer = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;
namespace http = websocketpp::http;

struct Timed {
  uint64_t t_ns = 0;
  std::shared_ptr<const std::string> payload;
};

struct ClientState {
  uint64_t id = 0;
  Hdl hdl;
  Session session;
  std::map<std::pair<uint32_t, std::string>, Timed> held;  // (channel, key) → newest not yet sent
};

}  // namespace

struct Gateway::Impl {
  using SubscribeHandler = Gateway::SubscribeHandler;
  using CallHandler = Gateway::CallHandler;
  using HttpHandler = Gateway::HttpHandler;
  GatewayOptions o;
  std::vector<Channel> channels;
  std::vector<Service> services;
  CallHandler on_call;
  HttpHandler on_http;
  SubscribeHandler on_subscribe;
  WsServer server;
  std::thread io_thread;
  // io thread only:
  std::map<Hdl, std::shared_ptr<ClientState>, std::owner_less<Hdl>> clients;
  std::map<uint64_t, Hdl> hdl_of;
  uint64_t next_client = 0;
  std::map<uint32_t, std::map<std::string, Timed>> cache;
  std::unique_ptr<asio::steady_timer> flush_timer;
  bool flush_armed = false;
  // any thread:
  std::unique_ptr<std::atomic<int>[]> subs;
  uint32_t max_channel = 0;
  mutable std::mutex stats_mu;
  GatewayStats stats;
  std::atomic<bool> started{false};

  const Channel* FindChannel(uint32_t id) const {
    for (const auto& c : channels)
      if (c.id == id) return &c;
    return nullptr;
  }
  std::shared_ptr<ClientState> Find(Hdl h) {
    auto it = clients.find(h);
    return it == clients.end() ? nullptr : it->second;
  }
  size_t Queued(const ClientState& c) {
    websocketpp::lib::error_code ec;
    auto con = server.get_con_from_hdl(c.hdl, ec);
    return ec || !con ? 0 : con->get_buffered_amount();
  }
  void Send(const ClientState& c, const std::string& bytes, websocketpp::frame::opcode::value op) {
    websocketpp::lib::error_code ec;
    server.send(c.hdl, bytes, op, ec);
    if (ec) spdlog::debug("console: send to client {}: {}", c.id, ec.message());
  }
  void SendText(const ClientState& c, const std::string& text) { Send(c, text, websocketpp::frame::opcode::text); }

  void Count(uint64_t GatewayStats::*field, uint64_t n = 1) {
    std::lock_guard<std::mutex> lock(stats_mu);
    stats.*field += n;
  }

  // Sends or holds one message for one client, per delivery.h.
  void DeliverTo(ClientState& c, const Channel& ch, const Timed& m, const std::string& key) {
    auto sub = c.session.sub_of_channel.find(ch.id);
    if (sub == c.session.sub_of_channel.end()) return;
    const auto slot = std::make_pair(ch.id, key);
    // Never overtake a held older message of the same slot: replace it.
    if (!c.held.count(slot) && Decide(ch.is_frame, Queued(c), o.delivery) == Delivery::kSend) {
      Send(c, MessageDataFrame(sub->second, m.t_ns, *m.payload), websocketpp::frame::opcode::binary);
      Count(ch.is_frame ? &GatewayStats::frames_sent : &GatewayStats::messages_sent);
      return;
    }
    if (c.held.count(slot)) Count(&GatewayStats::replaced);
    c.held[slot] = m;
    ArmFlush();
  }

  void Deliver(uint32_t channel_id, Timed m, const std::string& key) {
    const Channel* ch = FindChannel(channel_id);
    if (!ch) return;
    cache[channel_id][key] = m;
    for (auto& [h, c] : clients) DeliverTo(*c, *ch, m, key);
  }

  void ArmFlush() {
    if (flush_armed || !flush_timer) return;
    flush_armed = true;
    flush_timer->expires_after(std::chrono::milliseconds(5));
    flush_timer->async_wait([this](const asio::error_code& ec) {
      flush_armed = false;
      if (!ec) Flush();
    });
  }

  // Sends held messages to clients whose queue has drained.
  void Flush() {
    bool left = false;
    for (auto& [h, c] : clients) {
      for (auto it = c->held.begin(); it != c->held.end();) {
        const Channel* ch = FindChannel(it->first.first);
        auto sub = c->session.sub_of_channel.find(it->first.first);
        if (!ch || sub == c->session.sub_of_channel.end()) {
          it = c->held.erase(it);
        } else if (Decide(ch->is_frame, Queued(*c), o.delivery) == Delivery::kSend) {
          Send(*c, MessageDataFrame(sub->second, it->second.t_ns, *it->second.payload), websocketpp::frame::opcode::binary);
          Count(ch->is_frame ? &GatewayStats::frames_sent : &GatewayStats::messages_sent);
          it = c->held.erase(it);
        } else {
          left = true;
          ++it;
        }
      }
    }
    if (left) ArmFlush();
  }

  bool MayCommand(const std::string& resource) const { return TokenEquals(QueryParam(resource, "token"), o.token); }

  bool Validate(Hdl h) {
    auto con = server.get_con_from_hdl(h);
    const auto& protos = con->get_requested_subprotocols();
    if (std::find(protos.begin(), protos.end(), kSubprotocol) == protos.end()) {
      con->set_status(http::status_code::bad_request);
      con->set_body(std::string("subprotocol ") + kSubprotocol + " required\n");
      return false;
    }
    if (!MayCommand(con->get_resource()) && !o.view_without_token) {
      con->set_status(http::status_code::unauthorized);
      con->set_body("access token required (?token=...)\n");
      return false;
    }
    if (clients.size() >= o.max_clients) {
      con->set_status(http::status_code::service_unavailable);
      con->set_body("too many clients\n");
      return false;
    }
    con->select_subprotocol(kSubprotocol);
    return true;
  }

  void Open(Hdl h) {
    auto con = server.get_con_from_hdl(h);
    auto c = std::make_shared<ClientState>();
    c->id = ++next_client;
    c->hdl = h;
    c->session.may_command = MayCommand(con->get_resource());
    clients[h] = c;
    hdl_of[c->id] = h;
    {
      std::lock_guard<std::mutex> lock(stats_mu);
      stats.clients = static_cast<int>(clients.size());
    }
    spdlog::info("console: client {} connected from {} ({})", c->id, con->get_remote_endpoint(),
                 c->session.may_command ? "command" : "view only");
    SendText(*c, ServerInfoJson(o.server_name, std::to_string(reinterpret_cast<uintptr_t>(this)), c->session.may_command));
    SendText(*c, AdvertiseJson(channels));
    SendText(*c, AdvertiseServicesJson(services));
  }

  void Close(Hdl h) {
    auto c = Find(h);
    if (!c) return;
    for (const auto& [ch, sub] : c->session.sub_of_channel)
      if (ch <= max_channel) --subs[ch];
    hdl_of.erase(c->id);
    clients.erase(h);
    std::lock_guard<std::mutex> lock(stats_mu);
    stats.clients = static_cast<int>(clients.size());
    spdlog::info("console: client {} disconnected", c->id);
  }

  void Message(Hdl h, WsServer::message_ptr m) {
    auto c = Find(h);
    if (!c) return;
    Reaction r;
    try {
      const std::string& p = m->get_payload();
      r = m->get_opcode() == websocketpp::frame::opcode::text ? HandleText(c->session, p, channels, o.limits)
                                                               : HandleBinary(c->session, p, services, o.limits);
    } catch (const std::exception& e) {  // HandleText/Binary do not throw by contract; belt and braces
      r = Reaction();
      r.text.push_back(StatusJson(StatusLevel::kError, std::string("refused: ") + e.what()));
      r.errors = 1;
    }
    if (r.errors) Count(&GatewayStats::refused, static_cast<uint64_t>(r.errors));
    for (const auto& t : r.text) SendText(*c, t);
    for (uint32_t ch : r.unsubscribed_channels) {
      if (ch <= max_channel) --subs[ch];
      for (auto it = c->held.begin(); it != c->held.end();) it = it->first.first == ch ? c->held.erase(it) : std::next(it);
    }
    for (uint32_t ch : r.subscribed_channels) {
      if (ch <= max_channel) ++subs[ch];
      const Channel* channel = FindChannel(ch);
      for (const auto& [key, cached] : cache[ch]) DeliverTo(*c, *channel, cached, key);
      if (on_subscribe) on_subscribe(ch);
    }
    if (r.call) {
      for (const auto& s : services)
        if (s.id == r.call->service_id) on_call(c->id, s, *r.call);
    }
  }

  void Http(Hdl h) {
    auto con = server.get_con_from_hdl(h);
    const std::string method = con->get_request().get_method();
    HttpReply r;
    if (method != "GET" && method != "HEAD") {
      r = {405, "text/plain; charset=utf-8", "method not allowed\n"};
    } else {
      try {
        r = on_http(con->get_resource(), MayCommand(con->get_resource()));
      } catch (const std::exception& e) {
        r = {500, "text/plain; charset=utf-8", std::string("error: ") + e.what() + "\n"};
      }
    }
    con->set_status(static_cast<http::status_code::value>(r.status));
    con->append_header("Content-Type", r.content_type);
    con->append_header("Cache-Control", "no-store");
    con->append_header("X-Content-Type-Options", "nosniff");
    con->set_body(method == "HEAD" ? std::string() : r.body);
  }

  template <typename Fn>
  void Post(Fn fn) {
    if (!started) return;
    asio::post(server.get_io_service(), std::move(fn));
  }
};

Gateway::Gateway(GatewayOptions options, std::vector<Channel> channels, std::vector<Service> services,
                 CallHandler on_call, HttpHandler on_http, SubscribeHandler on_subscribe)
    : impl_(std::make_unique<Impl>()) {
  impl_->on_subscribe = std::move(on_subscribe);
  impl_->o = std::move(options);
  impl_->channels = std::move(channels);
  impl_->services = std::move(services);
  impl_->on_call = std::move(on_call);
  impl_->on_http = std::move(on_http);
  for (const auto& c : impl_->channels) impl_->max_channel = std::max(impl_->max_channel, c.id);
  impl_->subs = std::make_unique<std::atomic<int>[]>(impl_->max_channel + 1);
  for (uint32_t i = 0; i <= impl_->max_channel; ++i) impl_->subs[i] = 0;
}

Gateway::~Gateway() { Stop(); }

Status Gateway::Start() {
  Impl& d = *impl_;
  asio::error_code aec;
  const auto address = asio::ip::make_address(d.o.bind, aec);
  if (aec) return InvalidInput("bind address '" + d.o.bind + "': " + aec.message());
  d.server.clear_access_channels(websocketpp::log::alevel::all);
  d.server.clear_error_channels(websocketpp::log::elevel::all);
  d.server.set_error_channels(websocketpp::log::elevel::fatal);
  d.server.get_alog().set_ostream(&std::cerr);
  d.server.get_elog().set_ostream(&std::cerr);
  d.server.init_asio();
  d.server.set_reuse_addr(true);
  // Past this size websocketpp closes the connection (1009); below it, and
  // above limits.max_message_bytes, HandleText/HandleBinary refuse with a status.
  d.server.set_max_message_size(d.o.limits.max_message_bytes * 4 + 1024);
  d.server.set_max_http_body_size(64 * 1024);
  d.server.set_validate_handler([&d](Hdl h) { return d.Validate(h); });
  d.server.set_open_handler([&d](Hdl h) { d.Open(h); });
  d.server.set_close_handler([&d](Hdl h) { d.Close(h); });
  d.server.set_fail_handler([&d](Hdl h) { d.Close(h); });
  d.server.set_message_handler([&d](Hdl h, WsServer::message_ptr m) { d.Message(h, m); });
  d.server.set_http_handler([&d](Hdl h) { d.Http(h); });
  // A small kernel send buffer: what a slow client has not read stays in the
  // gateway's queue, where Decide() sees it (and keeps only the latest).
  d.server.set_socket_init_handler([&d](Hdl, asio::ip::tcp::socket& s) {
    asio::error_code ec;
    s.set_option(asio::socket_base::send_buffer_size(static_cast<int>(d.o.delivery.frame_queue_bytes)), ec);
    s.set_option(asio::ip::tcp::no_delay(true), ec);
  });
  websocketpp::lib::error_code ec;
  d.server.listen(asio::ip::tcp::endpoint(address, d.o.port), ec);
  if (ec) return Status(StatusCode::kFailed, "cannot listen on " + d.o.bind + ":" + std::to_string(d.o.port) + ": " + ec.message());
  d.server.start_accept(ec);
  if (ec) return Status(StatusCode::kFailed, "cannot accept: " + ec.message());
  bound_port_ = d.server.get_local_endpoint(aec).port();
  if (aec) return Status(StatusCode::kFailed, "local endpoint: " + aec.message());
  d.flush_timer = std::make_unique<asio::steady_timer>(d.server.get_io_service());
  d.started = true;
  d.io_thread = std::thread([&d] {
    try {
      d.server.run();
    } catch (const std::exception& e) {
      spdlog::error("console: io loop ended: {}", e.what());
    }
  });
  return Status::Ok();
}

void Gateway::Stop() {
  Impl& d = *impl_;
  if (!d.started.exchange(false)) return;
  asio::post(d.server.get_io_service(), [&d] {
    websocketpp::lib::error_code ec;
    d.server.stop_listening(ec);
    if (d.flush_timer) d.flush_timer->cancel();
    for (auto& [h, c] : d.clients) d.server.close(h, websocketpp::close::status::going_away, "server stopping", ec);
    d.server.stop();
  });
  if (d.io_thread.joinable()) d.io_thread.join();
}

void Gateway::Publish(uint32_t channel_id, uint64_t receive_time_ns, std::shared_ptr<const std::string> payload,
                      const std::string& cache_key) {
  impl_->Post([this, channel_id, m = Timed{receive_time_ns, std::move(payload)}, cache_key] {
    impl_->Deliver(channel_id, m, cache_key);
  });
}

void Gateway::SendServiceResponse(uint64_t client, uint32_t service_id, uint32_t call_id, std::string payload) {
  impl_->Post([this, client, service_id, call_id, payload = std::move(payload)] {
    auto it = impl_->hdl_of.find(client);
    if (it == impl_->hdl_of.end()) return;  // the caller left
    if (auto c = impl_->Find(it->second))
      impl_->Send(*c, ServiceResponseFrame(service_id, call_id, "json", payload), websocketpp::frame::opcode::binary);
  });
}

void Gateway::SendServiceFailure(uint64_t client, uint32_t service_id, uint32_t call_id, std::string message) {
  impl_->Post([this, client, service_id, call_id, message = std::move(message)] {
    auto it = impl_->hdl_of.find(client);
    if (it == impl_->hdl_of.end()) return;
    if (auto c = impl_->Find(it->second)) {
      impl_->SendText(*c, StatusJson(StatusLevel::kError, message));
      impl_->SendText(*c, ServiceCallFailureJson(service_id, call_id, message));
    }
  });
}

int Gateway::subscribers(uint32_t channel_id) const {
  return channel_id <= impl_->max_channel ? impl_->subs[channel_id].load() : 0;
}

GatewayStats Gateway::stats() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mu);
  return impl_->stats;
}

}  // namespace semvs::console
