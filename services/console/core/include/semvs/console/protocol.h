#pragma once
// The Foxglove WebSocket protocol, subprotocol "foxglove.websocket.v1", as the
// console gateway speaks it: pure functions over explicit session state, no
// sockets and no DDS (the adapter owns both).
//
// Server → client (text): serverInfo, status, advertise, unadvertise,
//   advertiseServices, serviceCallFailure.
// Server → client (binary, integers little-endian):
//   0x01 message data   = op u8 | subscription id u32 | receive time ns u64 | payload
//   0x03 service reply  = op u8 | service id u32 | call id u32 | enc len u32 | enc | payload
// Client → server (text): subscribe {subscriptions:[{id, channelId}]},
//   unsubscribe {subscriptionIds:[...]}; other ops → a status error.
// Client → server (binary): 0x02 service call = op u8 | service id u32 |
//   call id u32 | enc len u32 | enc | payload (encoding "json" only).
//
// Every malformed, unknown or oversized client message yields a `status`
// message of level 2 (error) naming the fault; nothing a client sends can
// throw out of HandleText / HandleBinary.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace semvs::console {

inline constexpr char kSubprotocol[] = "foxglove.websocket.v1";

enum class StatusLevel : int { kInfo = 0, kWarning = 1, kError = 2 };

// A channel the server offers: one semvs topic (or a derived view of one).
struct Channel {
  uint32_t id = 0;
  std::string topic;        // e.g. "/semvs/stage/state"
  std::string encoding;     // "json"
  std::string schema_name;  // e.g. "semvs.msg.StageState" or "foxglove.CompressedImage"
  std::string schema;       // JSON Schema text
  bool is_frame = false;    // large, latest-only delivery under backpressure
};

// A service the server offers: one semvs request/reply pair.
struct Service {
  uint32_t id = 0;
  std::string name;         // e.g. "/semvs/supervisor"
  std::string type;         // e.g. "semvs.msg.SupervisorRequest"
  std::string request_schema;
  std::string response_schema;
  bool is_command = true;   // needs the access token
};

// What one connected client has asked for. Owned by the adapter, one per
// connection; only HandleText / HandleBinary change it.
struct Session {
  bool may_command = false;                    // presented the access token
  std::map<uint32_t, uint32_t> channel_of_sub; // subscription id → channel id
  std::map<uint32_t, uint32_t> sub_of_channel; // channel id → subscription id
};

// A decoded service call the adapter must perform.
struct ServiceCall {
  uint32_t service_id = 0;
  uint32_t call_id = 0;
  std::string encoding;
  std::string payload;
};

// The effect of one client message.
struct Reaction {
  std::vector<std::string> text;                 // text messages to send back
  std::vector<uint32_t> subscribed_channels;     // newly subscribed (send cached latest)
  std::vector<uint32_t> unsubscribed_channels;
  std::optional<ServiceCall> call;               // a service call to perform
  int errors = 0;                                // status errors among `text` (refusals)
};

// Limits applied to client input.
struct Limits {
  size_t max_message_bytes = 64 * 1024;  // text or binary, from a client
  size_t max_subscriptions = 256;
};

std::string ServerInfoJson(const std::string& name, const std::string& session_id, bool may_command);
std::string AdvertiseJson(const std::vector<Channel>& channels);
std::string UnadvertiseJson(const std::vector<uint32_t>& channel_ids);
std::string AdvertiseServicesJson(const std::vector<Service>& services);
std::string StatusJson(StatusLevel level, const std::string& message);
std::string ServiceCallFailureJson(uint32_t service_id, uint32_t call_id, const std::string& message);

// Binary frames.
std::string MessageDataFrame(uint32_t subscription_id, uint64_t receive_time_ns, std::string_view payload);
std::string ServiceResponseFrame(uint32_t service_id, uint32_t call_id, std::string_view encoding,
                                 std::string_view payload);

// Handles a text message (subscribe / unsubscribe) against the offered channels.
Reaction HandleText(Session& session, std::string_view text, const std::vector<Channel>& channels,
                    const Limits& limits);
// Handles a binary message (service call request) against the offered services;
// refuses commands of a session without the token.
Reaction HandleBinary(Session& session, std::string_view bytes, const std::vector<Service>& services,
                      const Limits& limits);

// The value of `key` in the query string of a request target ("/?token=abc"),
// percent-decoded; empty when absent.
std::string QueryParam(std::string_view target, std::string_view key);
// Constant-time comparison (an access token must not leak by timing).
bool TokenEquals(std::string_view a, std::string_view b);
// A fresh random token: `bytes` bytes from the OS entropy source, hex.
std::string NewToken(size_t bytes = 16);

}  // namespace semvs::console
