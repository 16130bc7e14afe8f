#pragma once
// The `semvs` command registry. Each service adds its commands by compiling a
// source file into the `semvs` target (target_sources(semvs PRIVATE ...)) that
// registers them with SEMVS_CLI_COMMAND. Names may have two words
// ("bench render", "stage"): the dispatcher tries the two-word name first.
//
// A command gets argc/argv with argv[0] set to its full name and parses its own
// options (CLI11); it returns the process exit code.
#include <functional>
#include <map>
#include <string>

namespace semvs::cli {

using CommandFn = std::function<int(int argc, char** argv)>;

struct Command {
  std::string summary;
  CommandFn run;
};

std::map<std::string, Command>& Registry();

struct CommandRegistrar {
  CommandRegistrar(const std::string& name, const std::string& summary, CommandFn fn) {
    Registry()[name] = Command{summary, std::move(fn)};
  }
};

// Path of the running `semvs` binary's folder (service executables live there).
std::string BinaryDir();

}  // namespace semvs::cli

#define SEMVS_CLI_CONCAT_(a, b) a##b
#define SEMVS_CLI_CONCAT(a, b) SEMVS_CLI_CONCAT_(a, b)
#define SEMVS_CLI_COMMAND(name, summary, fn) \
  static ::semvs::cli::CommandRegistrar SEMVS_CLI_CONCAT(semvs_cli_reg_, __LINE__)(name, summary, fn)
