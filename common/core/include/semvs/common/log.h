#pragma once
// Logging: spdlog, one logger per process named after the service.
#include <spdlog/spdlog.h>

#include <string>

namespace semvs {
// Sets the default logger: "[time] [service] [level] message" on stderr.
// level: trace|debug|info|warn|error|off.
void InitLogging(const std::string& name, const std::string& level = "info");
}  // namespace semvs
