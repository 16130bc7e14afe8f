// `semvs bench console [--json]`: figures of the console gateway.
//
// Starts stage, imaging (simulator, streaming 512x512 frames at --rate-hz) and
// semvs-console as separate processes on a private domain (loopback), then:
//  phase A: one fast headless client (websocketpp, in this process) subscribed
//           to the compressed frame channel, what the console page paints;
//  phase B: the same plus a slow client (a raw socket with a 64 KiB receive
//           buffer that reads one WebSocket message per second) subscribed to
//           the raw and the compressed frame channels.
// Latency: frame header stamp (imaging, system clock) → receipt of the decoded
// message by the fast client (same host, same clock); not browser paint
// (the browser test prints stamp → paint separately). The loop period is the
// frames' inter-arrival time at a DDS reader in this process: the same in A
// and B means the slow client did not slow the pipeline. cpu_percent: the
// gateway's user+system time over wall time (100 = one core), phase A.
// dds_latency_*: the same stamp → a DDS reader in this process, i.e. what the
// imaging service alone adds (the stamp is the scan start); the gateway's own
// share is the difference.
#include <websocketpp/config/asio_no_tls_client.hpp>
#include <websocketpp/client.hpp>

#include <CLI/CLI.hpp>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <nlohmann/json.hpp>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>
#include <utility>

#include "ImagingPubSubTypes.h"
#include "semvs/cli/command.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/signals.h"
#include "semvs/dds/topics.h"
#include "semvs/launcher/launcher.h"

namespace semvs::console {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using SysClock = std::chrono::system_clock;

double NowMs() { return std::chrono::duration<double, std::milli>(SysClock::now().time_since_epoch()).count(); }

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))];
}

// The fast client: subscribes to one channel and records stamp → receipt latency.
class FastClient {
 public:
  FastClient(const std::string& ws_url, const std::string& topic) : topic_(topic) {
    c_.clear_access_channels(websocketpp::log::alevel::all);
    c_.clear_error_channels(websocketpp::log::elevel::all);
    c_.init_asio();
    c_.set_message_handler([this](websocketpp::connection_hdl h, Client::message_ptr m) { OnMessage(h, m); });
    websocketpp::lib::error_code ec;
    auto con = c_.get_connection(ws_url, ec);
    if (ec) throw std::runtime_error("client: " + ec.message());
    con->add_subprotocol("foxglove.websocket.v1");
    c_.connect(con);
    thread_ = std::thread([this] { c_.run(); });
  }
  ~FastClient() {
    c_.stop();
    if (thread_.joinable()) thread_.join();
  }
  // Latencies since the last call (ms), and frames counted.
  std::vector<double> Take() {
    std::lock_guard<std::mutex> lock(mu_);
    return std::exchange(latencies_, {});
  }
  bool subscribed() const { return subscribed_; }

 private:
  using Client = websocketpp::client<websocketpp::config::asio_client>;
  void OnMessage(websocketpp::connection_hdl h, Client::message_ptr m) {
    const std::string& p = m->get_payload();
    if (m->get_opcode() == websocketpp::frame::opcode::text) {
      const json j = json::parse(p, nullptr, false);
      if (j.is_discarded() || j.value("op", "") != "advertise") return;
      for (const auto& ch : j["channels"])
        if (ch["topic"] == topic_) {
          json sub = {{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", ch["id"]}}}}};
          websocketpp::lib::error_code ec;
          c_.send(h, sub.dump(), websocketpp::frame::opcode::text, ec);
          subscribed_ = !ec;
        }
      return;
    }
    if (p.size() < 13 || p[0] != 1) return;
    const json j = json::parse(p.begin() + 13, p.end(), nullptr, false);
    if (j.is_discarded() || !j.contains("timestamp")) return;
    const double stamp_ms = j["timestamp"]["sec"].get<double>() * 1e3 + j["timestamp"]["nsec"].get<double>() / 1e6;
    std::lock_guard<std::mutex> lock(mu_);
    latencies_.push_back(NowMs() - stamp_ms);
  }
  std::string topic_;
  Client c_;
  std::thread thread_;
  std::mutex mu_;
  std::vector<double> latencies_;
  std::atomic<bool> subscribed_{false};
};

// The slow client: a plain socket, a small receive buffer, one message a second.
class SlowClient {
 public:
  SlowClient(const std::string& host, int port, const std::string& token, double read_hz) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    const int rcvbuf = 64 * 1024;
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    inet_pton(AF_INET, host.c_str(), &a.sin_addr);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error("slow client: connect");
    const std::string req = "GET /?token=" + token + " HTTP/1.1\r\nHost: " + host + ":" + std::to_string(port) +
                            "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: c2VtdnMtc2xvdy1jbGllbnQ=\r\n"
                            "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
    WriteAll(req);
    std::string head;
    char ch;
    while (head.find("\r\n\r\n") == std::string::npos && recv(fd_, &ch, 1, 0) == 1) head.push_back(ch);
    if (head.rfind("HTTP/1.1 101", 0) != 0) throw std::runtime_error("slow client: handshake: " + head.substr(0, 40));
    thread_ = std::thread([this, read_hz] { Loop(read_hz); });
  }
  ~SlowClient() {
    stop_ = true;
    shutdown(fd_, SHUT_RDWR);
    if (thread_.joinable()) thread_.join();
    close(fd_);
  }
  int frames_read() const { return frames_; }
  uint64_t max_seq_gap() const { return max_gap_; }

 private:
  void WriteAll(const std::string& s) {
    size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) throw std::runtime_error("slow client: send");
      off += static_cast<size_t>(n);
    }
  }
  bool ReadExact(std::string* out, size_t n) {
    out->resize(n);
    size_t off = 0;
    while (off < n) {
      const ssize_t r = recv(fd_, out->data() + off, n - off, 0);
      if (r <= 0) return false;
      off += static_cast<size_t>(r);
    }
    return true;
  }
  // One server message (unmasked, unfragmented as the gateway sends them).
  bool ReadMessage(int* opcode, std::string* payload) {
    std::string h;
    if (!ReadExact(&h, 2)) return false;
    *opcode = h[0] & 0x0f;
    uint64_t len = static_cast<uint8_t>(h[1]) & 0x7f;
    std::string ext;
    if (len == 126 && ReadExact(&ext, 2)) len = (uint64_t{static_cast<uint8_t>(ext[0])} << 8) | static_cast<uint8_t>(ext[1]);
    else if (len == 127 && ReadExact(&ext, 8)) {
      len = 0;
      for (char c : ext) len = (len << 8) | static_cast<uint8_t>(c);
    }
    return ReadExact(payload, len);
  }
  void SendText(const std::string& text) {
    std::string f(1, '\x81');  // FIN + text; masked, minimal length encoding (RFC 6455 §5.2)
    if (text.size() < 126) {
      f.push_back(static_cast<char>(0x80 | text.size()));
    } else {
      f.push_back(static_cast<char>(0x80 | 126));
      f.push_back(static_cast<char>(text.size() >> 8));
      f.push_back(static_cast<char>(text.size() & 0xff));
    }
    const char mask[4] = {0x12, 0x34, 0x56, 0x78};
    f.append(mask, 4);
    for (size_t i = 0; i < text.size(); ++i) f.push_back(static_cast<char>(text[i] ^ mask[i % 4]));
    WriteAll(f);
  }
  void Loop(double read_hz) {
    int op = 0;
    std::string p;
    while (!stop_ && ReadMessage(&op, &p)) {  // serverInfo, advertise...: read at full speed
      if (op != 1) continue;
      const json j = json::parse(p, nullptr, false);
      if (j.is_discarded() || j.value("op", "") != "advertise") continue;
      json subs = json::array();
      for (const auto& ch : j["channels"])
        if (ch["topic"] == "/semvs/imaging/frame" || ch["topic"] == "/semvs/imaging/frame/compressed")
          subs.push_back({{"id", ch["id"]}, {"channelId", ch["id"]}});
      SendText(json{{"op", "subscribe"}, {"subscriptions", subs}}.dump());
      break;
    }
    uint64_t last_seq = 0;
    const auto period = std::chrono::duration<double>(1.0 / read_hz);
    while (!stop_) {
      std::this_thread::sleep_for(period);  // the slow reader's pace (its behaviour, not a synchronisation)
      if (!ReadMessage(&op, &p)) return;
      if (op != 2 || p.size() < 13 || p[0] != 1) continue;
      const json j = json::parse(p.begin() + 13, p.end(), nullptr, false);
      if (j.is_discarded() || !j.contains("seq")) continue;
      const uint64_t seq = j["seq"].get<uint64_t>();
      if (last_seq && seq > last_seq) max_gap_ = std::max<uint64_t>(max_gap_, seq - last_seq);
      last_seq = seq;
      ++frames_;
    }
  }
  int fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<int> frames_{0};
  std::atomic<uint64_t> max_gap_{0};
};

double CpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(in)), {});
  const size_t close_paren = s.rfind(')');
  std::istringstream rest(s.substr(close_paren + 2));
  std::string field;
  double ut = 0, st = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) ut = std::stod(field);
    if (i == 15) st = std::stod(field);
  }
  return (ut + st) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

struct Phase {
  std::vector<double> latencies_ms, periods_ms, dds_latencies_ms;
  double cpu_percent = 0;
  json ToJson() const {
    return {{"frames_received", latencies_ms.size()},
            {"latency_p50_ms", Percentile(latencies_ms, 0.5)},
            {"latency_p99_ms", Percentile(latencies_ms, 0.99)},
            {"dds_latency_p50_ms", Percentile(dds_latencies_ms, 0.5)},
            {"dds_latency_p99_ms", Percentile(dds_latencies_ms, 0.99)},
            {"loop_period_p50_ms", Percentile(periods_ms, 0.5)},
            {"loop_period_p99_ms", Percentile(periods_ms, 0.99)},
            {"frame_rate_hz", periods_ms.empty() ? 0.0 : 1000.0 / Percentile(periods_ms, 0.5)},
            {"cpu_percent", cpu_percent}};
  }
};

// Records frames' inter-arrival at a DDS reader and the client's latencies for `seconds`.
Phase Measure(dds::Reader<msg::Frame>& frames, FastClient& fast, pid_t console, double seconds) {
  Phase ph;
  fast.Take();
  msg::Frame f;
  dds::SampleInfo info;
  while (frames.TakeNext(&f, &info)) {}
  const double cpu0 = CpuSeconds(console);
  const auto t0 = std::chrono::steady_clock::now();
  const auto end = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
  std::optional<std::chrono::steady_clock::time_point> last;
  while (std::chrono::steady_clock::now() < end && !dds::TerminationRequested()) {
    if (!frames.WaitTake(&f, 500ms)) continue;
    const auto now = std::chrono::steady_clock::now();
    ph.dds_latencies_ms.push_back(NowMs() - (f.header().stamp().sec() * 1e3 + f.header().stamp().nanosec() / 1e6));
    if (last) ph.periods_ms.push_back(std::chrono::duration<double, std::milli>(now - *last).count());
    last = now;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ph.cpu_percent = 100.0 * (CpuSeconds(console) - cpu0) / wall;
  ph.latencies_ms = fast.Take();
  return ph;
}

std::optional<json> StartLine(const std::string& log_path, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(log_path);
    for (std::string line; std::getline(in, line);)
      if (line.rfind("{\"url\"", 0) == 0) return json::parse(line);
    std::this_thread::sleep_for(100ms);  // polling the log file the console writes
  }
  return std::nullopt;
}

int RunBench(int argc, char** argv) {
  CLI::App app{"console gateway figures: frame latency, CPU, a slow client vs the loop period", "semvs bench console"};
  bool json_out = false;
  double seconds = 15, rate_hz = 30, slow_hz = 1;
  app.add_flag("--json", json_out, "print only JSON on stdout");
  app.add_option("--seconds", seconds, "length of each phase")->capture_default_str()->check(CLI::Range(2.0, 600.0));
  app.add_option("--rate-hz", rate_hz, "imaging stream rate cap")->capture_default_str()->check(CLI::Range(1.0, 200.0));
  app.add_option("--slow-hz", slow_hz, "messages per second the slow client reads")->capture_default_str()->check(CLI::Range(0.1, 10.0));
  CLI11_PARSE(app, argc, argv);
  dds::InstallTerminationHandlers();

  const std::string log_dir = std::filesystem::temp_directory_path().string() + "/semvs-bench-console-" + std::to_string(getpid());
  launcher::Deployment d = launcher::Select(
      launcher::LoadDeployment(SourceRoot() + "/deploy/local.yaml", cli::BinaryDir()), {"stage", "imaging", "console"});
  launcher::LaunchOptions lo;
  lo.domain_id = dds::DefaultDomainId() ? dds::DefaultDomainId() : static_cast<uint32_t>(210 + getpid() % 20);
  lo.log_dir = log_dir;
  lo.verbose = !json_out;
  lo.service_args["imaging"] = {"--scenario", "thesis-sem-1000x", "--set", "streaming=true",
                                "--set", "stream_max_hz=" + std::to_string(rate_hz)};
  lo.service_args["console"] = {"--port", "0"};
  launcher::Launcher l(d, lo);
  if (Status s = l.StartAll(); !s.ok()) {
    std::fprintf(stderr, "semvs bench console: %s\n", s.message().c_str());
    return 1;
  }
  auto line = StartLine(l.Find("console")->log_path(), 20s);
  if (!line) {
    std::fprintf(stderr, "semvs bench console: no start line from the console\n");
    return 1;
  }
  const std::string ws = (*line)["ws"], token = (*line)["token"];
  std::smatch m;
  std::regex_match(ws, m, std::regex(R"(ws://([0-9.]+):([0-9]+)/)"));
  const std::string host = m[1];
  const int port = std::stoi(m[2]);
  auto frames = l.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageStream);
  frames->WaitForMatch(1, 10s);
  const pid_t console_pid = l.Find("console")->pid();

  FastClient fast(ws + "?token=" + token, "/semvs/imaging/frame/compressed");
  Phase a = Measure(*frames, fast, console_pid, seconds);
  Phase b;
  int slow_frames = 0;
  uint64_t slow_gap = 0;
  {
    SlowClient slow(host, port, token, slow_hz);
    b = Measure(*frames, fast, console_pid, seconds);
    slow_frames = slow.frames_read();
    slow_gap = slow.max_seq_gap();
  }
  l.StopAll();
  std::ifstream loadavg("/proc/loadavg");
  std::string load;
  std::getline(loadavg, load);
  const double pa = Percentile(a.periods_ms, 0.5), pb = Percentile(b.periods_ms, 0.5);
  json out = {{"latency_p50_ms", Percentile(a.latencies_ms, 0.5)},
              {"latency_p99_ms", Percentile(a.latencies_ms, 0.99)},
              {"latency_measured", "frame header stamp -> receipt by a headless websocketpp client (compressed channel)"},
              {"dds_latency_p50_ms", Percentile(a.dds_latencies_ms, 0.5)},
              {"dds_latency_measured", "frame header stamp -> a DDS reader in the bench process (what imaging itself adds)"},
              {"cpu_percent", a.cpu_percent},
              {"clients", 1},
              {"frame", {{"width", 512}, {"height", 512}, {"rate_cap_hz", rate_hz}}},
              {"fast_client_only", a.ToJson()},
              {"with_slow_client", b.ToJson()},
              {"slow_client", {{"read_hz", slow_hz}, {"frames_read", slow_frames}, {"max_seq_gap", slow_gap}}},
              {"clients_with_slow", 2},
              {"loop_period_change_percent", pa > 0 ? 100.0 * (pb - pa) / pa : 0.0},
              {"seconds_per_phase", seconds},
              {"load_avg", load}};
  if (json_out) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::printf("frame stamp -> client receipt: p50 %.1f ms, p99 %.1f ms (%zu frames); gateway CPU %.1f %%\n",
                Percentile(a.latencies_ms, 0.5), Percentile(a.latencies_ms, 0.99), a.latencies_ms.size(), a.cpu_percent);
    std::printf("loop period p50: %.2f ms alone, %.2f ms with a slow client (%d frames read, max seq gap %lu)\n", pa, pb,
                slow_frames, static_cast<unsigned long>(slow_gap));
  }
  return a.latencies_ms.empty() ? 1 : 0;
}

}  // namespace

SEMVS_CLI_COMMAND("bench console", "console gateway: frame latency, CPU, slow-client backpressure", RunBench);

}  // namespace semvs::console
