#include "semvs/console/protocol.h"

#include <nlohmann/json.hpp>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

namespace semvs::console {
namespace {

using nlohmann::json;

void PutU32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void PutU64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
uint32_t GetU32(std::string_view b, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t{static_cast<uint8_t>(b[at + i])} << (8 * i);
  return v;
}

void Refuse(Reaction* r, const std::string& message) {
  r->text.push_back(StatusJson(StatusLevel::kError, message));
  ++r->errors;
}

Reaction Error(const std::string& message) {
  Reaction r;
  Refuse(&r, message);
  return r;
}

// A JSON number that is a whole uint32, or nullopt.
std::optional<uint32_t> AsU32(const json& v) {
  if (!v.is_number_integer() && !v.is_number_unsigned()) return std::nullopt;
  const auto i = v.get<int64_t>();
  if (i < 0 || i > static_cast<int64_t>(UINT32_MAX)) return std::nullopt;
  return static_cast<uint32_t>(i);
}

bool HasChannel(const std::vector<Channel>& channels, uint32_t id) {
  for (const auto& c : channels)
    if (c.id == id) return true;
  return false;
}

void Subscribe(Session& s, const json& msg, const std::vector<Channel>& channels, const Limits& limits, Reaction* r) {
  if (!msg.contains("subscriptions") || !msg["subscriptions"].is_array()) {
    Refuse(r, "subscribe: 'subscriptions' must be an array");
    return;
  }
  for (const auto& sub : msg["subscriptions"]) {
    const auto id = sub.is_object() && sub.contains("id") ? AsU32(sub["id"]) : std::nullopt;
    const auto ch = sub.is_object() && sub.contains("channelId") ? AsU32(sub["channelId"]) : std::nullopt;
    if (!id || !ch) {
      Refuse(r, "subscribe: each subscription needs integer 'id' and 'channelId'");
    } else if (!HasChannel(channels, *ch)) {
      Refuse(r, "subscribe: unknown channel " + std::to_string(*ch));
    } else if (s.channel_of_sub.count(*id)) {
      Refuse(r, "subscribe: subscription id " + std::to_string(*id) + " is in use");
    } else if (s.sub_of_channel.count(*ch)) {
      Refuse(r, "subscribe: channel " + std::to_string(*ch) + " is already subscribed");
    } else if (s.channel_of_sub.size() >= limits.max_subscriptions) {
      Refuse(r, "subscribe: too many subscriptions");
    } else {
      s.channel_of_sub[*id] = *ch;
      s.sub_of_channel[*ch] = *id;
      r->subscribed_channels.push_back(*ch);
    }
  }
}

void Unsubscribe(Session& s, const json& msg, Reaction* r) {
  if (!msg.contains("subscriptionIds") || !msg["subscriptionIds"].is_array()) {
    Refuse(r, "unsubscribe: 'subscriptionIds' must be an array");
    return;
  }
  for (const auto& v : msg["subscriptionIds"]) {
    const auto id = AsU32(v);
    auto it = id ? s.channel_of_sub.find(*id) : s.channel_of_sub.end();
    if (it == s.channel_of_sub.end()) {
      Refuse(r, "unsubscribe: unknown subscription " + v.dump());
      continue;
    }
    r->unsubscribed_channels.push_back(it->second);
    s.sub_of_channel.erase(it->second);
    s.channel_of_sub.erase(it);
  }
}

}  // namespace

std::string ServerInfoJson(const std::string& name, const std::string& session_id, bool may_command) {
  json j = {{"op", "serverInfo"},
            {"name", name},
            {"capabilities", json::array({"services"})},
            {"supportedEncodings", json::array({"json"})},
            {"metadata", {{"access", may_command ? "command" : "view"}}},
            {"sessionId", session_id}};
  return j.dump();
}

std::string AdvertiseJson(const std::vector<Channel>& channels) {
  json list = json::array();
  for (const auto& c : channels)
    list.push_back({{"id", c.id}, {"topic", c.topic}, {"encoding", c.encoding}, {"schemaName", c.schema_name},
                    {"schema", c.schema}, {"schemaEncoding", "jsonschema"}});
  return json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string UnadvertiseJson(const std::vector<uint32_t>& channel_ids) {
  return json{{"op", "unadvertise"}, {"channelIds", channel_ids}}.dump();
}

std::string AdvertiseServicesJson(const std::vector<Service>& services) {
  json list = json::array();
  for (const auto& s : services) {
    list.push_back({{"id", s.id}, {"name", s.name}, {"type", s.type},
                    {"requestSchema", s.request_schema}, {"responseSchema", s.response_schema},
                    {"request", {{"encoding", "json"}, {"schemaName", s.type}, {"schemaEncoding", "jsonschema"},
                                 {"schema", s.request_schema}}},
                    {"response", {{"encoding", "json"}, {"schemaName", s.type + "Reply"},
                                  {"schemaEncoding", "jsonschema"}, {"schema", s.response_schema}}}});
  }
  return json{{"op", "advertiseServices"}, {"services", list}}.dump();
}

std::string StatusJson(StatusLevel level, const std::string& message) {
  return json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}}.dump(
      -1, ' ', false, json::error_handler_t::replace);
}

std::string ServiceCallFailureJson(uint32_t service_id, uint32_t call_id, const std::string& message) {
  return json{{"op", "serviceCallFailure"}, {"serviceId", service_id}, {"callId", call_id}, {"message", message}}.dump(
      -1, ' ', false, json::error_handler_t::replace);
}

std::string MessageDataFrame(uint32_t subscription_id, uint64_t receive_time_ns, std::string_view payload) {
  std::string out;
  out.reserve(13 + payload.size());
  out.push_back(0x01);
  PutU32(&out, subscription_id);
  PutU64(&out, receive_time_ns);
  out.append(payload);
  return out;
}

std::string ServiceResponseFrame(uint32_t service_id, uint32_t call_id, std::string_view encoding,
                                 std::string_view payload) {
  std::string out;
  out.reserve(13 + encoding.size() + payload.size());
  out.push_back(0x03);
  PutU32(&out, service_id);
  PutU32(&out, call_id);
  PutU32(&out, static_cast<uint32_t>(encoding.size()));
  out.append(encoding);
  out.append(payload);
  return out;
}

Reaction HandleText(Session& session, std::string_view text, const std::vector<Channel>& channels,
                    const Limits& limits) {
  if (text.size() > limits.max_message_bytes)
    return Error("message of " + std::to_string(text.size()) + " bytes exceeds the limit of " +
                 std::to_string(limits.max_message_bytes) + "; refused");
  const json msg = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (msg.is_discarded()) return Error("malformed JSON; refused");
  if (!msg.is_object() || !msg.contains("op") || !msg["op"].is_string())
    return Error("a text message must be a JSON object with a string 'op'; refused");
  const std::string op = msg["op"].get<std::string>();
  Reaction r;
  if (op == "subscribe") Subscribe(session, msg, channels, limits, &r);
  else if (op == "unsubscribe") Unsubscribe(session, msg, &r);
  else Refuse(&r, "unsupported op '" + op + "'; refused");
  return r;
}

Reaction HandleBinary(Session& session, std::string_view bytes, const std::vector<Service>& services,
                      const Limits& limits) {
  if (bytes.size() > limits.max_message_bytes)
    return Error("message of " + std::to_string(bytes.size()) + " bytes exceeds the limit of " +
                 std::to_string(limits.max_message_bytes) + "; refused");
  if (bytes.empty() || static_cast<uint8_t>(bytes[0]) != 0x02)
    return Error(bytes.empty() ? "empty binary message; refused"
                               : "unsupported binary opcode " + std::to_string(static_cast<uint8_t>(bytes[0])) + "; refused");
  if (bytes.size() < 13) return Error("service call request shorter than its header; refused");
  ServiceCall call;
  call.service_id = GetU32(bytes, 1);
  call.call_id = GetU32(bytes, 5);
  const uint32_t enc_len = GetU32(bytes, 9);
  if (enc_len > bytes.size() - 13) return Error("service call request: encoding length past the end; refused");
  call.encoding = std::string(bytes.substr(13, enc_len));
  call.payload = std::string(bytes.substr(13 + enc_len));
  Reaction r;
  const Service* service = nullptr;
  for (const auto& s : services)
    if (s.id == call.service_id) service = &s;
  std::string refusal;
  if (!service) refusal = "unknown service " + std::to_string(call.service_id);
  else if (call.encoding != "json") refusal = "unsupported encoding '" + call.encoding + "' (json only)";
  else if (service->is_command && !session.may_command)
    refusal = "commands need the access token (connect with ?token=...); refused";
  if (!refusal.empty()) {
    Refuse(&r, refusal);
    r.text.push_back(ServiceCallFailureJson(call.service_id, call.call_id, refusal));
    return r;
  }
  r.call = std::move(call);
  return r;
}

std::string QueryParam(std::string_view target, std::string_view key) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return "";
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const size_t amp = rest.find('&');
    std::string_view pair = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view() : rest.substr(amp + 1);
    const size_t eq = pair.find('=');
    if (pair.substr(0, eq) != key || eq == std::string_view::npos) continue;
    std::string out;
    std::string_view v = pair.substr(eq + 1);
    for (size_t i = 0; i < v.size(); ++i) {
      if (v[i] == '%' && i + 2 < v.size() && std::isxdigit(static_cast<unsigned char>(v[i + 1])) &&
          std::isxdigit(static_cast<unsigned char>(v[i + 2]))) {
        out.push_back(static_cast<char>(std::strtol(std::string(v.substr(i + 1, 2)).c_str(), nullptr, 16)));
        i += 2;
      } else {
        out.push_back(v[i] == '+' ? ' ' : v[i]);
      }
    }
    return out;
  }
  return "";
}

bool TokenEquals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::string NewToken(size_t bytes) {
  std::ifstream urandom("/dev/urandom", std::ios::binary);
  std::string raw(bytes, '\0');
  if (!urandom.read(raw.data(), static_cast<std::streamsize>(bytes)))
    throw std::runtime_error("cannot read /dev/urandom for the access token");
  std::string hex;
  char buf[3];
  for (unsigned char c : raw) {
    std::snprintf(buf, sizeof buf, "%02x", c);
    hex += buf;
  }
  return hex;
}

}  // namespace semvs::console
