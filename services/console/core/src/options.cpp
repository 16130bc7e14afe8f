#include "semvs/console/options.h"

#include <arpa/inet.h>

#include <cstring>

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

bool ConsoleOptions::IsValid(std::string* why) const {
  std::string w;
  if (!IsIpLiteral(bind)) w = "bind must be an IPv4 or IPv6 address literal, not '" + bind + "'";
  else if (port < 0 || port > 65535) w = "port must lie in [0, 65535]";
  else if (!token.empty() && token.size() < 16) w = "token must be at least 16 characters (or empty: generated)";
  else if (token.find_first_of("&=?#% ") != std::string::npos) w = "token must not contain & = ? # % or spaces";
  else if (max_clients < 1 || max_clients > 256) w = "max_clients must lie in [1, 256]";
  else if (max_message_bytes < 1024 || max_message_bytes > 16 * 1024 * 1024) w = "max_message_bytes must lie in [1024, 16 MiB]";
  else if (reports_dir.empty()) w = "reports_dir must not be empty";
  else if (health_period_ms < 50 || health_period_ms > 60000) w = "health_period_ms must lie in [50, 60000]";
  else if (!(call_timeout_s > 0 && call_timeout_s <= 600)) w = "call_timeout_s must lie in (0, 600]";
  else if (!(run_timeout_s >= call_timeout_s)) w = "run_timeout_s must be >= call_timeout_s";
  else if (!preview.IsValid(&w)) {
  } else if (!delivery.IsValid(&w)) {
  }
  if (why) *why = w;
  return w.empty();
}

ConsoleOptions ReadConsoleOptions(const YAML::Node& n) {
  ConsoleOptions o;
  RejectUnknownKeys(n, {"bind", "port", "token", "view_without_token", "max_clients", "max_message_bytes",
                        "reports_dir", "preview", "frame_queue_bytes", "small_queue_bytes", "health_period_ms",
                        "call_timeout_s", "run_timeout_s", "device_id"},
                    "console config");
  ReadOpt(n, "bind", &o.bind);
  ReadOpt(n, "port", &o.port);
  ReadOpt(n, "token", &o.token);
  ReadOpt(n, "view_without_token", &o.view_without_token);
  ReadOpt(n, "max_clients", &o.max_clients);
  ReadOpt(n, "max_message_bytes", &o.max_message_bytes);
  ReadOpt(n, "reports_dir", &o.reports_dir);
  ReadOpt(n, "frame_queue_bytes", &o.delivery.frame_queue_bytes);
  ReadOpt(n, "small_queue_bytes", &o.delivery.small_queue_bytes);
  ReadOpt(n, "health_period_ms", &o.health_period_ms);
  ReadOpt(n, "call_timeout_s", &o.call_timeout_s);
  ReadOpt(n, "run_timeout_s", &o.run_timeout_s);
  ReadOpt(n, "device_id", &o.device_id);
  if (n && n["preview"]) {
    const YAML::Node p = n["preview"];
    RejectUnknownKeys(p, {"max_width_px", "format", "jpeg_quality"}, "console config: preview");
    ReadOpt(p, "max_width_px", &o.preview.max_width_px);
    ReadOpt(p, "format", &o.preview.format);
    ReadOpt(p, "jpeg_quality", &o.preview.jpeg_quality);
  }
  return o;
}

}  // namespace semvs::console
