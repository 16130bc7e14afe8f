#pragma once
// Options of semvs-console (YAML / --set key=value; --port, --bind, --token,
// --view-without-token and --reports-dir on the command line override them).
//
// | key | default | meaning |
// | bind | 127.0.0.1 | address to listen on (an IP literal; only loopback unless told) |
// | port | 8765 | TCP port of the page and the WebSocket (0: any free port) |
// | token | (random) | access token for commands; empty: a fresh 128-bit one per start |
// | view_without_token | false | accept connections without the token, view only |
// | max_clients | 16 | concurrent WebSocket clients |
// | max_message_bytes | 65536 | largest client message accepted (bigger: refused) |
// | reports_dir | semvs-reports | run reports listed and served (the supervisor's report_dir) |
// | preview.max_width_px / format / jpeg_quality | 512 / jpeg / 80 | compressed frame channel |
// | frame_queue_bytes | 262144 | a frame waits (latest only) while more is queued to a client |
// | small_queue_bytes | 65536 | a small message waits (latest per channel) while more is queued |
// | health_period_ms | 500 | service table publication period |
// | call_timeout_s | 10 | first reply of a service call |
// | run_timeout_s | 1800 | later replies of a long call (a positioning run) |
// | device_id | 0 | stage device of STAGE STOP |
#include <yaml-cpp/yaml.h>

#include <string>

#include "semvs/console/delivery.h"
#include "semvs/console/preview.h"

namespace semvs::console {

struct ConsoleOptions {
  std::string bind = "127.0.0.1";
  int port = 8765;
  std::string token;
  bool view_without_token = false;
  int max_clients = 16;
  int max_message_bytes = 64 * 1024;
  std::string reports_dir = "semvs-reports";
  PreviewOptions preview;
  DeliveryLimits delivery;
  int health_period_ms = 500;
  double call_timeout_s = 10;
  double run_timeout_s = 1800;
  uint32_t device_id = 0;

  bool IsValid(std::string* why) const;
};

// Reads the keys above (unknown keys refused with InputError).
ConsoleOptions ReadConsoleOptions(const YAML::Node& node);

// True for 127.0.0.0/8 and ::1.
bool IsLoopback(const std::string& address);

}  // namespace semvs::console
