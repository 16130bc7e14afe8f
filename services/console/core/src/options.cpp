#include "semvs/console/options.h"

#include <arpa/inet.h>

#include <cstring>

#include "semvs/common/option_table.h"
#include "semvs/common/yaml_options.h"

namespace semvs::console {
namespace {
bool IsIpLiteral(const std::string& a) {
  unsigned char buf[16];
  return inet_pton(AF_INET, a.c_str(), buf) == 1 || inet_pton(AF_INET6, a.c_str(), buf) == 1;
}
}  // namespace

bool IsLoopback(const std::string& a) {
  unsigned char buf[16];
  if (inet_pton(AF_INET, a.c_str(), buf) == 1) return buf[0] == 127;
  return a == "::1";
}

const OptionTable<PreviewOptions>& PreviewOptionTable() {
  using P = PreviewOptions;
  static const auto table = OptionTable<P>("console config: preview")
                                .Add("max_width_px", &P::max_width_px, InRange(16, 8192),
                                     "wider frames are downsampled (area) to this width")
                                .Add("format", &P::format, OneOf{{"jpeg", "png"}}, "encoding of the frame channel")
                                .Add("jpeg_quality", &P::jpeg_quality, InRange(1, 100), "JPEG quality");
  return table;
}

const OptionTable<ConsoleOptions>& ConsoleOptionTable() {
  using O = ConsoleOptions;
  using Bytes = std::function<size_t&(O&)>;
  static const auto table =
      OptionTable<O>("console config")
          .Add("bind", &O::bind, "an IPv4 or IPv6 literal",
               [](const std::string& a) {
                 return IsIpLiteral(a) ? std::string()
                                       : "bind must be an IPv4 or IPv6 address literal, not '" + a + "'";
               },
               "address to listen on (loopback unless told otherwise; `--bind`)")
          .Add("port", &O::port, InRange(0, 65535), "TCP port of the page and the WebSocket (0: any free port; `--port`)")
          .Add("token", &O::token, "empty, or >= 16 characters without & = ? # % or spaces",
               [](const std::string& t) {
                 if (!t.empty() && t.size() < 16) return std::string("token must be at least 16 characters (or empty: generated)");
                 if (t.find_first_of("&=?#% ") != std::string::npos)
                   return std::string("token must not contain & = ? # % or spaces");
                 return std::string();
               },
               "access token for commands; empty: a fresh 128-bit one per start (`--token`)")
          .Add("view_without_token", &O::view_without_token, "accept connections without the token, view only")
          .Add("max_clients", &O::max_clients, InRange(1, 256), "concurrent WebSocket clients")
          .Add("max_message_bytes", &O::max_message_bytes, InRange(1024, 16 * 1024 * 1024),
               "largest client message accepted (bigger: refused)")
          .Add("reports_dir", &O::reports_dir, "a directory",
               [](const std::string& d) { return d.empty() ? std::string("reports_dir must not be empty") : std::string(); },
               "run reports listed and served (the supervisor's report_dir; `--reports-dir`)")
          .Section("preview", &O::preview, &PreviewOptionTable(), {}, "the compressed frame channel")
          .AddVia<size_t>("frame_queue_bytes", Bytes([](O& o) -> size_t& { return o.delivery.frame_queue_bytes; }),
                          AtLeast(1024), "a frame waits (latest only) while more than this is queued to a client")
          .AddVia<size_t>("small_queue_bytes", Bytes([](O& o) -> size_t& { return o.delivery.small_queue_bytes; }),
                          AtLeast(1024), "a small message waits (latest per channel) while more is queued")
          .Add("health_period_ms", &O::health_period_ms, InRange(50, 60000), "service table publication period")
          .Add("call_timeout_s", &O::call_timeout_s, OpenClosed(0, 600), "first reply of a service call")
          .Add("run_timeout_s", &O::run_timeout_s, Seconds(), "later replies of a long call (a positioning run)")
          .Add("device_id", &O::device_id, AnyNumber(), "stage device of STAGE STOP")
          .Rule([](const O& o) {
            return o.run_timeout_s >= o.call_timeout_s ? std::string() : std::string("run_timeout_s must be >= call_timeout_s");
          });
  return table;
}

bool ConsoleOptions::IsValid(std::string* why) const { return ConsoleOptionTable().Validate(*this, why); }

ConsoleOptions ReadConsoleOptions(const YAML::Node& n) { return ConsoleOptionTable().Read(n); }

}  // namespace semvs::console
