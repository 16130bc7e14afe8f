// Fuzz target: the console's Foxglove WebSocket protocol handlers — client
// text (JSON subscribe / unsubscribe), client binary (service call requests)
// and the query string of the upgrade request, all client-controlled. The
// first byte picks the handler and whether the session holds the token; one
// session lives across several messages of an input (split at 0xff bytes).
// Beyond "no crash": the session never exceeds the subscription limit, and a
// session without the token never gets a command call through.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "semvs/console/protocol.h"

namespace {
using namespace semvs::console;

const std::vector<Channel>& Channels() {
  static const std::vector<Channel> c = {{1, "/semvs/stage/state", "json", "semvs.msg.StageState", "{}", false},
                                         {2, "/semvs/imaging/frame", "json", "foxglove.CompressedImage", "{}", true},
                                         {7, "/semvs/health", "json", "semvs.msg.Health", "{}", false}};
  return c;
}
const std::vector<Service>& Services() {
  static const std::vector<Service> s = {{1, "/semvs/supervisor", "semvs.msg.SupervisorRequest", "{}", "{}", true},
                                         {2, "/semvs/status", "semvs.msg.Query", "{}", "{}", false}};
  return s;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  Session session;
  session.may_command = data[0] & 0x80;
  Limits limits;
  limits.max_message_bytes = 4096;
  limits.max_subscriptions = 8;
  const std::string_view all(reinterpret_cast<const char*>(data + 1), size - 1);
  size_t start = 0;
  int k = data[0] & 0x7f;
  while (start <= all.size()) {
    size_t end = all.find('\xff', start);
    if (end == std::string_view::npos) end = all.size();
    const std::string_view msg = all.substr(start, end - start);
    switch (k++ % 3) {
      case 0: (void)HandleText(session, msg, Channels(), limits); break;
      case 1: {
        const Reaction r = HandleBinary(session, msg, Services(), limits);
        if (r.call && !session.may_command && r.call->service_id == 1) std::abort();  // a command without the token
        break;
      }
      default: (void)QueryParam(msg, "token"); break;
    }
    if (session.channel_of_sub.size() > limits.max_subscriptions) std::abort();
    start = end + 1;
  }
  return 0;
}
