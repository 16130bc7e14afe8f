// The zero-copy rows of `semvs bench transport`: FrameS/M/L over Fast DDS
// data sharing with loaned samples (common/dds frame_transport.h), one
// publisher and one FrameInput reader in two processes on this host.
//
// Method (the rows): the publisher loans a sample (ZeroCopyFrameWriter::Loan),
// renders the frame into it (a fill of the frame's value), stamps
// CLOCK_MONOTONIC after the fill (as imaging would stamp a frame it rendered
// in place) and writes it; the reader (FrameDelivery::kMiddleware: the
// handler runs on Fast DDS's data-sharing listener thread) takes the sample
// in place, records now - stamp, then checks the first and the last row
// against the frame's fill value (a wrong byte counts as corrupt). Two rows
// per size: a reliable reader ("zero-copy") and a best-effort one
// ("zero-copy-best-effort", the reader FrameInput's auto mode uses; frames
// before the first received are startup_lost). write_p50_us: stamp to
// write() returned, the writer's share. The peer's --fill copy (stamp, then
// copy into a loan, the old method) and --delivery loop stay for A/B runs;
// --clock wall stamps on the wall clock as imaging does, and the reader's
// FrameInput then logs where the time went (stamp, write, reception, handler).
// CPU per frame: process CPU time (all threads) over the measured frames.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <mutex>
#include <thread>

#include "bench_transport.h"
#include "semvs/cli/command.h"
#include "semvs/dds/dispatcher.h"
#include "semvs/dds/frame_transport.h"

namespace semvs::cli::bench {
namespace {

using namespace std::chrono_literals;
constexpr uint64_t kWarmupFrames = 3;

uint8_t FillValue(uint64_t seq) { return static_cast<uint8_t>(seq % 251); }


struct PeerArgs {
  std::string mode;
  std::string fill = "copy";       // copy: render, then Write() copies into a loan; in-place: render into the loan
  std::string delivery = "loop";   // FrameDelivery of the reader
  std::string reader = "reliable"; // ZeroCopyReliability of the reader
  std::string clock = "monotonic"; // of the stamps; wall: as imaging stamps, FrameInput then logs where the time went
  int width = 0, height = 0, count = 0, domain = 0;
  double rate_hz = 30;
};

// Now on the stamps' clock, ns (both peers use the same one).
int64_t StampNowNs(const PeerArgs& a) {
  if (a.clock == "monotonic") return MonotonicNs();
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int RunZeroCopyPub(const PeerArgs& a) {
  dds::ZeroCopyFrameWriter w(static_cast<uint32_t>(a.domain), "semvs-bench-zc-pub");
  const auto cls = dds::FrameClassFor(static_cast<uint64_t>(a.width) * a.height);
  if (!cls) {
    std::fprintf(stderr, "%dx%d exceeds the largest zero-copy class\n", a.width, a.height);
    return 2;
  }
  if (!w.WaitForMatch(*cls, 1, 20s)) {
    std::fprintf(stderr, "no zero-copy subscriber\n");
    return 1;
  }
  Frame f;
  f.image = cv::Mat(a.height, a.width, CV_8UC1);
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / a.rate_hz));
  auto next = std::chrono::steady_clock::now();
  int sent = 0;
  double cpu0 = 0;
  std::vector<double> write_us;  // stamp to write() returned: the writer's share of the latency
  for (int i = 0; i < a.count; ++i) {
    std::this_thread::sleep_until(next);  // the frame clock, not a synchronisation
    next += period;
    if (i == static_cast<int>(kWarmupFrames)) cpu0 = ProcessCpuUs();
    if (a.fill == "in-place") {
      std::optional<dds::LoanedFrame> loan = w.Loan(a.height, a.width, CV_8UC1);
      if (!loan) continue;
      Frame& lf = loan->frame();
      lf.seq = static_cast<uint64_t>(i);
      lf.image.setTo(FillValue(lf.seq));
      const int64_t stamp_ns = StampNowNs(a);  // after the fill, as imaging would stamp
      lf.stamp_s = static_cast<double>(stamp_ns) / 1e9;
      if (loan->Publish(0)) ++sent;
      if (i >= static_cast<int>(kWarmupFrames)) write_us.push_back(static_cast<double>(StampNowNs(a) - stamp_ns) / 1e3);
      continue;
    }
    f.seq = static_cast<uint64_t>(i);
    f.image.setTo(FillValue(f.seq));
    const int64_t stamp_ns = StampNowNs(a);
    f.stamp_s = static_cast<double>(stamp_ns) / 1e9;
    if (w.Write(f, 0)) ++sent;
    if (i >= static_cast<int>(kWarmupFrames)) write_us.push_back(static_cast<double>(StampNowNs(a) - stamp_ns) / 1e3);
  }
  const double cpu_us = ProcessCpuUs() - cpu0;
  w.WaitForAcknowledgments(5s);
  nlohmann::json out;
  out["sent"] = sent;
  out["cpu_us_per_frame"] = cpu_us / std::max(1, a.count - static_cast<int>(kWarmupFrames));
  out["write_p50_us"] = Percentile(write_us, 0.5);
  out["fill"] = a.fill;
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

// First and last row hold the frame's fill value.
bool RowsIntact(const Frame& f) {
  const uint8_t v = FillValue(f.seq);
  const auto row_ok = [&](int r) {
    const uint8_t* p = f.image.ptr<uint8_t>(r);
    return std::all_of(p, p + f.image.cols, [v](uint8_t b) { return b == v; });
  };
  return row_ok(0) && row_ok(f.image.rows - 1);
}

int RunZeroCopySub(const PeerArgs& a) {
  dds::ParticipantOptions o;
  o.domain_id = static_cast<uint32_t>(a.domain);
  o.profile = "semvs_shm_only";
  o.name = "semvs-bench-zc-sub";
  dds::Participant p(o);
  dds::Dispatcher d;
  std::vector<double> lat_us;
  lat_us.reserve(static_cast<size_t>(a.count));
  int received = 0, corrupt = 0;
  int64_t first_seq = -1;  // frames before it were lost before the path was up (start-up), the others in flight
  double cpu0 = 0, cpu1 = 0;
  auto last = std::chrono::steady_clock::now();
  std::mutex mu;  // the handler may run on the middleware's thread, the watchdog on the loop
  const auto handler = [&](const dds::FrameRef& ref) {
    std::lock_guard<std::mutex> lock(mu);
    const int64_t stamp_ns = static_cast<int64_t>(ref.frame.stamp_s * 1e9 + 0.5);
    const double us = static_cast<double>(StampNowNs(a) - stamp_ns) / 1e3;
    if (ref.frame.seq == kWarmupFrames) cpu0 = ProcessCpuUs();
    if (ref.frame.seq >= kWarmupFrames) lat_us.push_back(us);
    if (!RowsIntact(ref.frame)) ++corrupt;
    ++received;
    if (received == 1) first_seq = static_cast<int64_t>(ref.frame.seq);
    cpu1 = ProcessCpuUs();
    last = std::chrono::steady_clock::now();
    if (received >= a.count) d.Stop();
  };
  const dds::FrameDelivery delivery = a.delivery == "middleware" ? dds::FrameDelivery::kMiddleware
                                                                  : dds::FrameDelivery::kLoop;
  auto in = std::make_unique<dds::FrameInput>(
      p, d, dds::FrameTransport::kZeroCopy, handler,
      [&](const std::string& why) { std::fprintf(stderr, "%s\n", why.c_str()); ++corrupt; }, delivery,
      a.reader == "best-effort" ? dds::ZeroCopyReliability::kBestEffort : dds::ZeroCopyReliability::kReliable);
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(a.count * 1000 / a.rate_hz) + 25000);
  d.Every(100ms, [&] {
    std::lock_guard<std::mutex> lock(mu);
    const auto now = std::chrono::steady_clock::now();
    if (now > deadline || (received > 0 && now - last > 3s)) d.Stop();  // publisher done, the rest was lost
  });
  std::printf("{\"ready\":true}\n");
  std::fflush(stdout);
  d.Run();
  const uint64_t overwritten = in->stats().overwritten;
  in.reset();  // no handler runs past this (middleware delivery)
  nlohmann::json out;
  out["received"] = received;
  out["corrupt"] = corrupt;
  out["p50_us"] = Percentile(lat_us, 0.5);
  out["p99_us"] = Percentile(lat_us, 0.99);
  out["max_us"] = lat_us.empty() ? 0.0 : *std::max_element(lat_us.begin(), lat_us.end());
  out["cpu_us_per_frame"] = lat_us.size() > 1 ? (cpu1 - cpu0) / static_cast<double>(lat_us.size() - 1) : 0.0;
  out["overwritten"] = overwritten;
  out["first_seq"] = first_seq;
  out["delivery"] = a.delivery;
  out["reader"] = a.reader;
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

// Hidden: one end of a zero-copy measurement, started by `semvs bench transport`.
int RunZeroCopyPeer(int argc, char** argv) {
  CLI::App app{"zero-copy transport benchmark peer (internal)", "semvs bench transport-zc-peer"};
  PeerArgs a;
  app.add_option("mode", a.mode)->required()->check(CLI::IsMember({"pub", "sub"}));
  app.add_option("--width", a.width)->required()->check(CLI::Range(1, 16384));
  app.add_option("--height", a.height)->required()->check(CLI::Range(1, 16384));
  app.add_option("--count", a.count)->required()->check(CLI::Range(1, 1000000));
  app.add_option("--domain", a.domain)->required()->check(CLI::Range(0, 232));
  app.add_option("--rate-hz", a.rate_hz)->check(CLI::Range(0.1, 1000.0));
  app.add_option("--fill", a.fill)->check(CLI::IsMember({"copy", "in-place"}));
  app.add_option("--delivery", a.delivery)->check(CLI::IsMember({"loop", "middleware"}));
  app.add_option("--reader", a.reader)->check(CLI::IsMember({"reliable", "best-effort"}));
  app.add_option("--clock", a.clock)->check(CLI::IsMember({"monotonic", "wall"}));
  CLI11_PARSE(app, argc, argv);
  return a.mode == "pub" ? RunZeroCopyPub(a) : RunZeroCopySub(a);
}

SEMVS_CLI_COMMAND("bench transport-zc-peer", "(internal) one end of the zero-copy transport benchmark",
                  RunZeroCopyPeer);

}  // namespace

nlohmann::json RunZeroCopyRow(const std::string& self, const Size& s, double seconds, double rate_hz, int domain,
                              const std::string& dir, const std::string& reader) {
  const int count = static_cast<int>(seconds * rate_hz);
  const std::vector<std::string> common{"--width",  std::to_string(s.w),     "--height",
                                        std::to_string(s.h), "--count", std::to_string(count),
                                        "--domain", std::to_string(domain), "--rate-hz",
                                        std::to_string(rate_hz)};
  PairSpec spec;
  const std::string transport = reader == "reliable" ? "zero-copy" : "zero-copy-" + reader;
  spec.tag = SizeName(s) + "-" + transport;
  spec.seconds = seconds;
  spec.sub_cmd = {self, "bench", "transport-zc-peer", "sub", "--delivery", "middleware", "--reader", reader};
  spec.pub_cmd = {self, "bench", "transport-zc-peer", "pub", "--fill", "in-place"};
  spec.sub_cmd.insert(spec.sub_cmd.end(), common.begin(), common.end());
  spec.pub_cmd.insert(spec.pub_cmd.end(), common.begin(), common.end());
  const nlohmann::json j = RunPair(spec, dir);
  nlohmann::json r = MakeRow(s, transport, rate_hz, seconds, j["pub"], j["sub"]);
  const nlohmann::json sub = j["sub"].is_object() ? j["sub"] : nlohmann::json::object();  // a dead peer: null
  r["overwritten"] = sub.value("overwritten", 0);
  r["fill"] = "in-place";
  r["delivery"] = "middleware";
  r["reader"] = reader;
  r["write_p50_us"] = j["pub"].is_object() ? j["pub"].value("write_p50_us", 0.0) : 0.0;
  // Frames before the first received were written before the reader was
  // attached to the writer's pool (best effort: never repaired).
  if (reader != "reliable") r["startup_lost"] = std::max<int64_t>(0, sub.value("first_seq", int64_t{0}));
  return r;
}

}  // namespace semvs::cli::bench
