#include "gcs_emulator_process.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "semvs/common/yaml_options.h"

namespace semvs::bridges::testing {

GcsEmulator::GcsEmulator(const std::vector<std::string>& args, const std::string& log_dir) {
  namespace fs = std::filesystem;
  char tmpl[] = "/tmp/semvs-gcs-emu-XXXXXX";
  const char* d = ::mkdtemp(tmpl);
  if (!d) throw std::runtime_error("mkdtemp failed");
  dir_ = d;
  const std::string port_file = dir_ + "/ports";
  std::vector<std::string> argv = {Script(), "--port", "0", "--port-file", port_file};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string log = (log_dir.empty() ? dir_ : log_dir) + "/gcs_emulator.log";
  if (!log_dir.empty()) fs::create_directories(log_dir);
  process_ = std::make_unique<Process>("gcs_emulator", "/usr/bin/python3", argv, std::map<std::string, std::string>{},
                                       log);
  // The emulator writes the port file atomically once both ports listen.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!fs::exists(port_file)) {
    if (!process_->Running() || std::chrono::steady_clock::now() > deadline)
      throw std::runtime_error("gcs emulator did not start: " + process_->Log());
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // polls the condition (file present)
  }
  std::ifstream(port_file) >> port_ >> control_port_;
  control_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(control_port_));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(control_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
    throw std::runtime_error("cannot connect to the emulator's control port");
}

std::string GcsEmulator::Script() { return SourceRoot() + "/tests/bridges/gcs_emulator.py"; }

GcsEmulator::~GcsEmulator() {
  if (control_fd_ >= 0) ::close(control_fd_);
  process_.reset();
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

std::string GcsEmulator::Control(const std::string& request) {
  const std::string line = request + "\n";
  if (::send(control_fd_, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size()))
    throw std::runtime_error("control send failed");
  const bool multi = request.rfind("history", 0) == 0;
  std::string out, current;
  char c;
  while (::recv(control_fd_, &c, 1, 0) == 1) {
    if (c != '\n') {
      current += c;
      continue;
    }
    if (!multi) return current;
    if (current == "end") return out;
    out += current + "\n";
    current.clear();
  }
  throw std::runtime_error("control connection closed");
}

std::vector<std::string> GcsEmulator::History() {
  std::vector<std::string> lines;
  std::istringstream in(Control("history"));
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  return lines;
}

std::vector<std::string> GcsEmulator::Sent(const std::string& prefix) {
  std::vector<std::string> out;
  for (const std::string& l : History())
    if (l.rfind(prefix, 0) == 0) out.push_back(l);
  return out;
}

std::vector<double> GcsEmulator::SentTimes(const std::string& prefix) {
  std::vector<double> out;
  std::istringstream in(Control("history-t"));
  std::string l;
  while (std::getline(in, l)) {
    const size_t sp = l.find(' ');
    if (sp == std::string::npos) continue;
    if (l.compare(sp + 1, prefix.size(), prefix) == 0) out.push_back(std::stod(l.substr(0, sp)));
  }
  return out;
}

std::vector<double> GcsEmulator::Positions(bool* moving) {
  std::istringstream in(Control("state"));
  std::vector<double> p(6);
  for (double& v : p) in >> v;
  std::string m;
  in >> m;
  if (moving) *moving = m == "moving";
  return p;
}

}  // namespace semvs::bridges::testing
