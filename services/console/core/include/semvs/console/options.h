#pragma once
// Options of semvs-console (YAML / --set key=value; --port, --bind, --token,
// --view-without-token and --reports-dir on the command line override them).
// The table is ConsoleOptionTable() (docs/console.md carries it, generated).
#include <yaml-cpp/yaml.h>

#include <string>

#include "semvs/common/option_table.h"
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

// Reads the table's keys (unknown keys and wrong types refused with
// InputError); values are checked by IsValid, after command-line overrides.
ConsoleOptions ReadConsoleOptions(const YAML::Node& node);
const OptionTable<ConsoleOptions>& ConsoleOptionTable();

// True for 127.0.0.0/8 and ::1.
bool IsLoopback(const std::string& address);

}  // namespace semvs::console
