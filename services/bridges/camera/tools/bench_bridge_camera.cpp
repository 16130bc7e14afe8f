// `semvs bench bridge-camera`: the camera bridge against Aravis's fake GigE
// Vision camera (arv-fake-gv-camera-0.8 on 127.0.0.1), in a private network
// namespace (re-executes itself there through tools/netns-run.sh when the
// host's network is visible). Measures, over DDS as any subscriber sees it:
//  - streaming: `frames` 512x512 Mono8 frames at --rate-hz; fps from the
//    camera stamps of the frames, lost = frames the bridge counted lost
//    (block-id gaps, incomplete frames) + frames missing on DDS (seq gaps);
//  - step mode: `grabs` single-frame grabs, round trip from the request to
//    the frame's arrival (grab_p50_ms, grab_p99_ms).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "semvs/cli/command.h"
#include "semvs/common/process.h"
#include "semvs/common/yaml_options.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/health.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"

namespace semvs::bridges::camera {
namespace {

using namespace std::chrono_literals;
using Ms = std::chrono::duration<double, std::milli>;

bool OnlyLoopback() {
  std::ifstream dev("/proc/net/dev");  // this process's network namespace
  std::string line;
  int n = 0;
  bool lo = false;
  while (std::getline(dev, line)) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string name = line.substr(0, colon);
    name.erase(0, name.find_first_not_of(' '));
    ++n;
    lo = lo || name == "lo";
  }
  return n == 1 && lo;
}

bool GvcpBound() {
  std::ifstream udp("/proc/net/udp");
  std::string line;
  while (std::getline(udp, line))
    if (line.find(":0F74 ") != std::string::npos) return true;
  return false;
}

template <typename Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(20ms);  // polling interval of the condition
  }
  return true;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

long long Counter(const std::string& text, const std::string& key) {
  const auto p = text.find(key + "=");
  return p == std::string::npos ? -1 : std::stoll(text.substr(p + key.size() + 1));
}

std::string LoadAverage() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

struct Streamed {
  int frames = 0;
  uint64_t lost_on_dds = 0;
  double fps = 0;
  int width = 0, height = 0;
};

Streamed MeasureStream(dds::Reader<msg::Frame>& frames, int n) {
  Streamed s;
  uint64_t last_seq = 0;
  double first_stamp = 0, last_stamp = 0;
  msg::Frame f;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30 + n / 10);
  while (s.frames < n && std::chrono::steady_clock::now() < deadline) {
    if (!frames.WaitTake(&f, 5s)) break;
    if (f.request_id() != 0) continue;
    const double stamp = dds::ToSeconds(f.header().stamp());
    if (s.frames == 0) first_stamp = stamp;
    else if (f.header().seq() > last_seq + 1) s.lost_on_dds += f.header().seq() - last_seq - 1;
    last_seq = f.header().seq();
    last_stamp = stamp;
    s.width = static_cast<int>(f.width());
    s.height = static_cast<int>(f.height());
    ++s.frames;
  }
  if (s.frames > 1 && last_stamp > first_stamp) s.fps = (s.frames - 1) / (last_stamp - first_stamp);
  return s;
}

std::vector<double> MeasureGrabs(dds::Participant& p, dds::Reader<msg::Frame>& frames, int n, std::string* error) {
  dds::Client<msg::GrabRequest, msg::ColumnReply> grab(p, dds::topics::kImagingGrab);
  std::vector<double> ms;
  for (int i = 0; i < n; ++i) {
    msg::GrabRequest req;
    req.count(1);
    const auto t0 = std::chrono::steady_clock::now();
    const uint64_t id = grab.Send(&req, 10s);
    if (id == 0) return (*error = "no grab server", ms);
    msg::Frame f;
    bool got = false;
    while (!got && frames.WaitTake(&f, 10s)) got = f.request_id() == id;
    if (!got) return (*error = "grab " + std::to_string(i) + ": no frame within 10 s", ms);
    ms.push_back(Ms(std::chrono::steady_clock::now() - t0).count());
    const Result<msg::ColumnReply> done = grab.WaitReply(id, 10s);  // ACCEPTED
    const Result<msg::ColumnReply> ok = done.ok() && done->status().code() == msg::REPLY_ACCEPTED ? grab.WaitReply(id, 10s) : done;
    if (!ok.ok()) return (*error = "grab " + std::to_string(i) + ": " + ok.status().ToString(), ms);
  }
  return ms;
}

int RunBenchBridgeCamera(int argc, char** argv) {
  CLI::App app{"Benchmark semvs-bridge-camera against Aravis's fake GigE Vision camera (private network namespace)."};
  bool json = false;
  int frames = 300, grabs = 50;
  double rate_hz = 50;
  app.add_flag("--json", json, "print JSON only");
  app.add_option("--frames", frames, "streamed frames to count")->capture_default_str()->check(CLI::Range(10, 100000));
  app.add_option("--grabs", grabs, "step-mode grabs to time")->capture_default_str()->check(CLI::Range(1, 10000));
  app.add_option("--rate-hz", rate_hz, "camera frame rate while streaming")->capture_default_str()->check(CLI::Range(1.0, 200.0));
  CLI11_PARSE(app, argc, argv);

  if (!OnlyLoopback()) {  // never talk to a camera network: re-run in a private namespace
    const std::string runner = SourceRoot() + "/tools/netns-run.sh";
    std::vector<std::string> args = {runner, cli::BinaryDir() + "/semvs", "bench", "bridge-camera"};
    for (int i = 1; i < argc; ++i) args.emplace_back(argv[i]);
    std::vector<char*> cargs;
    for (auto& a : args) cargs.push_back(a.data());
    cargs.push_back(nullptr);
    execv(runner.c_str(), cargs.data());
    std::fprintf(stderr, "bench bridge-camera: cannot run %s: %s\n", runner.c_str(), std::strerror(errno));
    return 1;
  }
  const std::string dir = "/tmp/semvs-bench-bridge-camera-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const uint32_t domain = 210 + static_cast<uint32_t>(getpid() % 20);
  const std::map<std::string, std::string> env{{"SEMVS_DOMAIN", std::to_string(domain)}};
  auto fail = [&](const std::string& why) {
    std::fprintf(stderr, "bench bridge-camera: %s (logs in %s)\n", why.c_str(), dir.c_str());
    return 1;
  };
  Process cam("fake-camera", "/usr/bin/arv-fake-gv-camera-0.8", {"-i", "127.0.0.1", "-s", "BENCH"}, {}, dir + "/fake-camera.log");
  if (!WaitFor(GvcpBound, 10s)) return fail("the fake camera did not bind 127.0.0.1:3956");
  Process bridge("imaging", cli::BinaryDir() + "/semvs-bridge-camera",
                 {"--camera", "127.0.0.1", "--set", "streaming=true", "--set", "frame_rate_hz=" + std::to_string(rate_hz),
                  "--set", "roi.width=512", "--set", "roi.height=512", "--set", "pixel_format=Mono8"},
                 env, dir + "/bridge.log");
  dds::ParticipantOptions po;
  po.domain_id = domain;
  po.name = "bench-bridge-camera";
  dds::Participant p(po);
  dds::HealthMonitor health(p);
  auto reader = p.MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  if (!health.WaitHealthy("imaging", 30s)) return fail("the bridge did not report healthy");
  if (!reader->WaitForMatch(1, 10s)) return fail("no frame writer matched");

  const Streamed s = MeasureStream(*reader, frames);
  const std::string text = health.Snapshot()["imaging"].last.message();
  dds::Client<msg::ColumnCommand, msg::ColumnReply> column(p, dds::topics::kImagingCommand);
  msg::ColumnCommand off;
  off.kind(msg::COLUMN_SET_STREAMING);
  off.value(0);
  if (!column.Call(off, 10s).ok()) return fail("could not switch to step mode");
  std::string grab_error;
  const std::vector<double> ms = MeasureGrabs(p, *reader, grabs, &grab_error);
  const long long lost_camera = Counter(text, "lost_frames");
  bridge.Stop();
  cam.Stop();

  nlohmann::json out;
  out["fps"] = s.fps;
  out["lost"] = (lost_camera < 0 ? 0 : lost_camera) + static_cast<long long>(s.lost_on_dds) + (frames - s.frames);
  out["lost_by_camera"] = lost_camera;
  out["lost_on_dds"] = s.lost_on_dds;
  out["frames"] = s.frames;
  out["width"] = s.width;
  out["height"] = s.height;
  out["rate_hz"] = rate_hz;
  out["lost_packets"] = Counter(text, "lost_packets");
  out["grabs"] = ms.size();
  out["grab_p50_ms"] = Percentile(ms, 0.50);
  out["grab_p99_ms"] = Percentile(ms, 0.99);
  out["grab_error"] = grab_error;
  out["machine"] = std::to_string(std::thread::hardware_concurrency()) + " cores";
  out["uptime"] = LoadAverage();
  out["method"] = "fake GigE camera on 127.0.0.1 in a private netns; bridge streams 512x512 Mono8; "
                  "fps from camera stamps; grab = request to frame arrival over DDS (step mode)";
  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::printf("bridge-camera: %d frames %dx%d at %.1f fps, lost %lld; grab p50 %.2f ms p99 %.2f ms (%zu grabs); load %s\n",
                s.frames, s.width, s.height, s.fps, out["lost"].get<long long>(), out["grab_p50_ms"].get<double>(),
                out["grab_p99_ms"].get<double>(), ms.size(), out["uptime"].get<std::string>().c_str());
  }
  const bool met = s.fps >= 30 && out["lost"].get<long long>() == 0 && grab_error.empty();
  return met ? 0 : 1;
}

}  // namespace

SEMVS_CLI_COMMAND("bench bridge-camera", "camera bridge vs the fake GigE camera: fps, lost, grab p50/p99 (--json)",
                  RunBenchBridgeCamera);

}  // namespace semvs::bridges::camera
