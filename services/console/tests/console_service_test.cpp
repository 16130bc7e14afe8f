// Service-level tests of semvs-console: real processes on a private domain,
// a Foxglove WebSocket client (tests/foxglove_client.py, python3-websockets)
// and headless Chromium driven over the DevTools protocol
// (tests/browser_test.py). Screenshots land in build/test-logs/<test>/.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

struct StartLine {
  std::string url, ws, token, host;
  int port = 0;
};

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Waits (polling the file the service writes) for its one stdout line.
std::optional<StartLine> WaitStartLine(const std::string& stdout_path, Process& p, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline && p.Running()) {
    const std::string out = ReadFile(stdout_path);
    if (out.find('\n') != std::string::npos) {
      const auto j = nlohmann::json::parse(out.substr(0, out.find('\n')), nullptr, false);
      if (j.is_discarded()) return std::nullopt;
      StartLine s{j.value("url", ""), j.value("ws", ""), j.value("token", ""), "", 0};
      std::smatch m;
      if (std::regex_match(s.ws, m, std::regex(R"(ws://([0-9.]+):([0-9]+)/)"))) {
        s.host = m[1];
        s.port = std::stoi(m[2]);
      }
      return s;
    }
    p.Wait(50ms);  // returns early if the process exits
  }
  return std::nullopt;
}

// Starts the console with stdout to its own file (to check the start line alone).
Process& StartConsole(ServiceTest& t, const std::vector<std::string>& args, std::string* stdout_path) {
  *stdout_path = t.log_dir() + "/console.stdout";
  std::string cmd = "exec " + BinDir() + "/semvs-console --domain " + std::to_string(t.domain());
  for (const auto& a : args) cmd += " '" + a + "'";
  cmd += " >" + *stdout_path;
  return t.StartExecutable("console", "/bin/sh", {"-c", cmd});
}

bool CanConnect(const std::string& host, int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, host.c_str(), &a.sin_addr);
  const bool ok = connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  close(fd);
  return ok;
}

int RunPython(ServiceTest& t, const std::string& name, const std::vector<std::string>& args, std::string* log) {
  std::vector<std::string> full = {std::string(SEMVS_CONSOLE_TEST_DIR) + "/" + name};
  full.insert(full.end(), args.begin(), args.end());
  Process& p = t.StartExecutable(name, "/usr/bin/python3", full);
  const int rc = p.Wait(std::chrono::minutes(14));
  *log = p.Log();
  return rc;
}

TEST(ConsoleService, PrintsOneStartLineBindsWhereToldAndRefusesClientsWithoutTheToken) {
  ServiceTest t;
  std::string out;
  Process& c = StartConsole(t, {"--port", "0", "--bind", "127.0.0.2"}, &out);
  ASSERT_TRUE(t.WaitHealthy("console", 30s)) << c.Log();
  auto line = WaitStartLine(out, c, 10s);
  ASSERT_TRUE(line) << ReadFile(out) << c.Log();
  // Exactly one line, the three keys in order, the address we asked for.
  const std::string text = ReadFile(out);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_TRUE(std::regex_match(text, std::regex(
      R"(\{"url": "http://127\.0\.0\.2:[0-9]+/\?token=[0-9a-f]{32}", "ws": "ws://127\.0\.0\.2:[0-9]+/", "token": "[0-9a-f]{32}"\}\n)")))
      << text;
  EXPECT_EQ(line->host, "127.0.0.2");
  EXPECT_TRUE(CanConnect("127.0.0.2", line->port));
  EXPECT_FALSE(CanConnect("127.0.0.1", line->port)) << "bound beyond the address it was told";

  std::string log;
  EXPECT_EQ(RunPython(t, "foxglove_client.py", {"--ws", line->ws, "--token", line->token, "--check", "auth"}, &log), 0)
      << log;
  EXPECT_EQ(c.Stop(), 0) << c.Log();
}

TEST(ConsoleService, RefusesBadOptions) {
  ServiceTest t;
  Process& c = t.Start("console", {"--bind", "localhost"});
  EXPECT_EQ(c.Wait(20s), 2) << c.Log();
  EXPECT_NE(c.Log().find("address literal"), std::string::npos) << c.Log();
}

// `browser`: with autofocus, and the stage in real time (so a move lasts long
// enough for STAGE STOP to stop it; the default sim stage moves instantly).
void StartPipeline(ServiceTest& t, bool browser) {
  for (const char* s : {"stage", "imaging", "dfd", "servo", "autofocus", "supervisor"}) {
    if (!browser && std::string(s) == "autofocus") continue;
    std::vector<std::string> args;
    if (browser && std::string(s) == "stage") args = {"--set", "sim.time_mode=realtime"};
    if (std::string(s) == "imaging") args = {"--scenario", "thesis-sem-1000x"};
    if (std::string(s) == "supervisor") args = {"--set", "report_dir=" + t.log_dir() + "/reports", "--set", "max_iterations=150"};
    Process& p = t.Start(s, args);
    ASSERT_TRUE(t.WaitHealthy(s, 60s)) << p.Log();
  }
}

TEST(ConsoleService, SpeaksFoxgloveWebSocketToARealClient) {
  ServiceTest t;
  StartPipeline(t, false);
  if (HasFatalFailure()) return;
  std::string out;
  Process& c = StartConsole(t, {"--port", "0", "--view-without-token"}, &out);
  ASSERT_TRUE(t.WaitHealthy("console", 30s)) << c.Log();
  auto line = WaitStartLine(out, c, 10s);
  ASSERT_TRUE(line) << c.Log();
  EXPECT_EQ(line->host, "127.0.0.1");  // the default
  std::string log;
  EXPECT_EQ(RunPython(t, "foxglove_client.py", {"--ws", line->ws, "--token", line->token, "--check", "protocol"}, &log), 0)
      << log;
  // Everything it refused, it survived.
  EXPECT_TRUE(c.Running()) << c.Log();
  EXPECT_EQ(c.Stop(), 0) << c.Log();
}

TEST(ConsoleBrowser, OperatorTeachesPositionsAndStopsTheStage) {
  ServiceTest t;
  StartPipeline(t, true);
  if (HasFatalFailure()) return;
  std::string out;
  Process& c = StartConsole(t, {"--port", "0", "--reports-dir", t.log_dir() + "/reports"}, &out);
  ASSERT_TRUE(t.WaitHealthy("console", 30s)) << c.Log();
  auto line = WaitStartLine(out, c, 10s);
  ASSERT_TRUE(line) << c.Log();
  std::string log;
  EXPECT_EQ(RunPython(t, "browser_test.py",
                      {"--url", line->url, "--shots", t.log_dir(), "--services",
                       "stage,imaging,dfd,servo,autofocus,supervisor,console"},
                      &log),
            0)
      << log << "\n--- console ---\n" << c.Log();
  EXPECT_TRUE(c.Running()) << c.Log();
  EXPECT_EQ(c.Stop(), 0) << c.Log();
}

}  // namespace
}  // namespace semvs::testing
