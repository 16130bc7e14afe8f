// semvs: one entry point for every tool, benchmark and the main job.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "semvs/cli/command.h"
#include "semvs/common/check.h"

namespace semvs::cli {

std::map<std::string, Command>& Registry() {
  static std::map<std::string, Command> registry;
  return registry;
}

std::string BinaryDir() {
  std::error_code ec;
  auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

namespace {

void PrintUsage() {
  std::printf("usage: semvs COMMAND [options]   (semvs COMMAND --help for its options)\n\ncommands:\n");
  for (const auto& [name, cmd] : Registry()) std::printf("  %-22s %s\n", name.c_str(), cmd.summary.c_str());
  std::printf("\noptions of every command (they set the environment, so `up` and `demo` pass them on):\n"
              "  --security DIR         DDS-Security directory ($SEMVS_SECURITY; see `semvs security init`)\n"
              "  --identity NAME        identity of this tool in DIR ($SEMVS_IDENTITY, default cli)\n");
  if (!Registry().count("demo"))
    std::printf("  %-22s %s\n", "demo", "the simulated 6-DoF positioning (not built yet)");
}

int RunCommand(const std::string& name, int argc, char** argv, int skip) {
  std::vector<char*> args;
  std::string full = "semvs " + name;
  args.push_back(full.data());
  for (int i = skip; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  try {
    return Registry().at(name).run(static_cast<int>(args.size()) - 1, args.data());
  } catch (const semvs::InputError& e) {
    std::fprintf(stderr, "semvs %s: %s\n", name.c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semvs %s: error: %s\n", name.c_str(), e.what());
    return 1;
  }
}

// Takes "--security DIR" and "--identity NAME" (or --opt=value) out of the
// arguments of any command into $SEMVS_SECURITY / $SEMVS_IDENTITY: every
// participant the command makes (and every service `up`/`demo` starts)
// reads them there. Returns false (after a message) when a value is missing.
bool TakeGlobalOptions(int* argc, char** argv) {
  static const std::pair<const char*, const char*> kOptions[] = {{"--security", "SEMVS_SECURITY"},
                                                                 {"--identity", "SEMVS_IDENTITY"}};
  int out = 1;
  for (int i = 1; i < *argc; ++i) {
    bool taken = false;
    for (const auto& [flag, env] : kOptions) {
      const size_t n = std::strlen(flag);
      if (!std::strcmp(argv[i], flag)) {
        if (i + 1 >= *argc) {
          std::fprintf(stderr, "semvs: %s needs a value\n", flag);
          return false;
        }
        ::setenv(env, argv[++i], 1);
        taken = true;
      } else if (!std::strncmp(argv[i], flag, n) && argv[i][n] == '=') {
        ::setenv(env, argv[i] + n + 1, 1);
        taken = true;
      }
    }
    if (!taken) argv[out++] = argv[i];
  }
  *argc = out;
  argv[out] = nullptr;
  return true;
}

}  // namespace
}  // namespace semvs::cli

int main(int argc, char** argv) {
  using namespace semvs::cli;
  // Logs of every command (and of the libraries under it: the health
  // monitor's warnings) go to stderr; stdout carries only a command's output
  // (`--json`: JSON alone).
  spdlog::set_default_logger(spdlog::stderr_color_mt("semvs"));
  if (!TakeGlobalOptions(&argc, argv)) return 2;
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
      !std::strcmp(argv[1], "help")) {
    PrintUsage();
    return argc < 2 ? 2 : 0;
  }
  if (argc >= 3) {
    const std::string two = std::string(argv[1]) + " " + argv[2];
    if (Registry().count(two)) return RunCommand(two, argc, argv, 3);
  }
  const std::string one = argv[1];
  if (Registry().count(one)) return RunCommand(one, argc, argv, 2);
  if (one == "bench") {
    std::fprintf(stderr, "semvs bench: unknown benchmark '%s'. Available:\n", argc >= 3 ? argv[2] : "");
    for (const auto& [name, cmd] : Registry())
      if (name.rfind("bench ", 0) == 0) std::fprintf(stderr, "  %s\n", name.c_str());
    return 2;
  }
  std::fprintf(stderr, "semvs: unknown command '%s'\n\n", argv[1]);
  PrintUsage();
  return 2;
}
