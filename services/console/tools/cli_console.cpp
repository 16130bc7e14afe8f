// `semvs console [--port P] [--bind ADDR] [...]`: runs semvs-console in the
// foreground (this process becomes it: signals, exit code and the start line
// on stdout are the service's own). Every option goes to the service;
// `semvs console --help` lists them.
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "semvs/cli/command.h"

namespace semvs::console {
namespace {

int RunConsole(int argc, char** argv) {
  const std::string exe = cli::BinaryDir() + "/semvs-console";
  std::vector<char*> args;
  args.push_back(const_cast<char*>(exe.c_str()));
  for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  std::fflush(stdout);
  execv(exe.c_str(), args.data());
  std::fprintf(stderr, "semvs console: cannot run %s: %s\n", exe.c_str(), std::strerror(errno));
  return 1;
}

}  // namespace

SEMVS_CLI_COMMAND("console", "operator console + Foxglove WebSocket gateway in the foreground (--port, --bind, --help)",
                  RunConsole);

}  // namespace semvs::console
