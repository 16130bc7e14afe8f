// semvs_frame_peer: the two ends of the zero-copy / copying frame tests.
//   semvs_frame_peer pub --width W --height H --encoding mono8|mono16 --count N
//                        --zero-copy-readers K --copy-readers J [--fill copy|in-place] [--profile P]
//   semvs_frame_peer sub --transport copy|zero-copy|auto --width W --height H
//                        --encoding E --count N [--expect-path zero-copy|copy]
//                        [--delivery loop|middleware] [--profile P]
// --fill in-place renders the zero-copy frame straight into a loaned sample
// (ZeroCopyFrameWriter::Loan); --delivery middleware runs the handler on
// Fast DDS's data-sharing listener thread (FrameDelivery::kMiddleware).
// The publisher writes every frame on both paths, as imaging does (the
// plain zero-copy topic of its size class and the copying topic), once K
// zero-copy and J copying readers are matched; pixel (r, c) of frame s is
// (31 r + 7 c + 3 s) mod 2^bits. The subscriber reads through FrameInput,
// checks every byte and header field, and exits 0 only when it verified all
// N frames (and, with --expect-path, that they came by that path).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>

#include "semvs/dds/convert.h"
#include "semvs/dds/dispatcher.h"
#include "semvs/dds/frame_transport.h"
#include "semvs/dds/topics.h"

using namespace std::chrono_literals;

namespace semvs {
namespace {

struct Args {
  std::string mode, transport = "auto", encoding = "mono8", expect_path, profile = "semvs_loopback";
  std::string fill = "copy", delivery = "loop";
  int width = 640, height = 480, count = 10, zero_copy_readers = 0, copy_readers = 0;
};

uint32_t Pattern(int r, int c, uint64_t seq, bool mono16) {
  const uint32_t v = static_cast<uint32_t>(31 * r + 7 * c) + static_cast<uint32_t>(3 * seq);
  return mono16 ? (v & 0xffff) : (v & 0xff);
}

// Fills `f` (its image already rows x cols of the encoding) for frame `seq`.
void FillFrame(const Args& a, uint64_t seq, Frame& f) {
  const bool mono16 = a.encoding == "mono16";
  for (int r = 0; r < a.height; ++r)
    for (int c = 0; c < a.width; ++c) {
      if (mono16) f.image.at<uint16_t>(r, c) = static_cast<uint16_t>(Pattern(r, c, seq, true));
      else f.image.at<uint8_t>(r, c) = static_cast<uint8_t>(Pattern(r, c, seq, false));
    }
  f.seq = seq;
  f.stamp_s = 1000.0 + static_cast<double>(seq);
  f.pixel_size_um = 0.111;
  f.magnification = 1000;
  f.working_distance_mm = 10.5;
  f.dwell_time_us = 0.4;
  f.stage_pose = Pose6{1.5, -2.5, 3.5, 0.01, 0.02, 0.03};
}

Frame MakeFrame(const Args& a, uint64_t seq) {
  Frame f;
  f.image.create(a.height, a.width, a.encoding == "mono16" ? CV_16UC1 : CV_8UC1);
  FillFrame(a, seq, f);
  return f;
}

// The zero-copy write of frame `seq`, copied from `f` or rendered in place.
bool WriteZeroCopy(dds::ZeroCopyFrameWriter& zc, const Args& a, const Frame& f) {
  if (a.fill == "copy") return zc.Write(f, f.seq + 1);
  std::optional<dds::LoanedFrame> loan = zc.Loan(a.height, a.width, a.encoding == "mono16" ? CV_16UC1 : CV_8UC1);
  if (!loan) return false;
  FillFrame(a, f.seq, loan->frame());
  return loan->Publish(f.seq + 1);
}

std::string CheckFrame(const dds::FrameRef& ref, const Args& a) {
  const Frame& f = ref.frame;
  const bool mono16 = a.encoding == "mono16";
  if (f.image.cols != a.width || f.image.rows != a.height) return "wrong size";
  if (f.image.type() != (mono16 ? CV_16UC1 : CV_8UC1)) return "wrong encoding";
  if (ref.request_id != f.seq + 1) return "wrong request id";
  if (f.magnification != 1000 || f.working_distance_mm != 10.5 || f.dwell_time_us != 0.4 || f.pixel_size_um != 0.111)
    return "wrong column fields";
  if (std::abs(f.stamp_s - (1000.0 + static_cast<double>(f.seq))) > 1e-6) return "wrong stamp";
  if (!f.stage_pose || f.stage_pose->x_um != 1.5 || f.stage_pose->rz_rad != 0.03) return "wrong stage pose";
  for (int r = 0; r < a.height; ++r)
    for (int c = 0; c < a.width; ++c) {
      const uint32_t v = mono16 ? f.image.at<uint16_t>(r, c) : f.image.at<uint8_t>(r, c);
      if (v != Pattern(r, c, f.seq, mono16)) return "pixel mismatch at " + std::to_string(r) + "," + std::to_string(c);
    }
  return "";
}

dds::ParticipantOptions Options(const Args& a) {
  dds::ParticipantOptions o;
  o.domain_id = dds::DefaultDomainId();
  o.profile = a.profile;
  o.name = "semvs-frame-peer-" + a.mode;
  return o;
}

int RunPub(const Args& a) {
  dds::Participant p(Options(a));
  auto copy = p.MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  dds::ZeroCopyFrameWriter zc(p.options().domain_id, p.options().name);
  const uint64_t bytes = static_cast<uint64_t>(a.width) * a.height * (a.encoding == "mono16" ? 2 : 1);
  const auto cls = dds::FrameClassFor(bytes);
  if (!cls) {
    std::fprintf(stderr, "pub: %lu bytes exceed the zero-copy classes\n", static_cast<unsigned long>(bytes));
    return 2;
  }
  if (!zc.WaitForMatch(*cls, a.zero_copy_readers, 30s) || !copy->WaitForMatch(a.copy_readers, 30s)) {
    std::fprintf(stderr, "pub: readers not matched (zero-copy %d/%d, copy %d/%d)\n", zc.matched(),
                 a.zero_copy_readers, copy->matched(), a.copy_readers);
    return 1;
  }
  auto next = std::chrono::steady_clock::now();
  for (int i = 0; i < a.count; ++i) {
    std::this_thread::sleep_until(next);  // a 20 Hz frame clock, not a synchronisation
    next += 50ms;
    const Frame f = MakeFrame(a, static_cast<uint64_t>(i));
    if (!WriteZeroCopy(zc, a, f)) {
      std::fprintf(stderr, "pub: zero-copy write of frame %d refused\n", i);
      return 1;
    }
    msg::Frame m = dds::ToMsg(f);
    m.request_id(f.seq + 1);
    if (!copy->Write(m)) {
      std::fprintf(stderr, "pub: copying write of frame %d refused\n", i);
      return 1;
    }
  }
  if (!zc.WaitForAcknowledgments(20s) || !copy->WaitForAcknowledgments(20s)) {
    std::fprintf(stderr, "pub: frames not acknowledged\n");
    return 1;
  }
  // Stay until the readers are done and gone: a data-sharing reader still
  // holding or queueing samples of a writer whose process exits can crash
  // in Fast DDS 2.9 (seen with 2048x2048 frames; docs/topics.md).
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while ((zc.matched() > 0 || copy->matched() > 0) && std::chrono::steady_clock::now() < deadline)
    copy->WaitForMatch(1 << 30, 100ms);  // a bounded wait on the match condition, re-checked
  std::printf("pub: sent %d frames on both paths\n", a.count);
  return 0;
}

int RunSub(const Args& a) {
  const Result<dds::FrameTransport> t = dds::ParseFrameTransport(a.transport);
  if (!t.ok()) {
    std::fprintf(stderr, "sub: %s\n", t.status().message().c_str());
    return 2;
  }
  dds::Participant p(Options(a));
  dds::Dispatcher d;
  int good = 0;
  std::string error;
  std::mutex mu;  // middleware delivery: the handler runs beside the loop's timer
  const dds::FrameDelivery delivery = a.delivery == "middleware" ? dds::FrameDelivery::kMiddleware
                                                                  : dds::FrameDelivery::kLoop;
  dds::FrameInput in(
      p, d, *t,
      [&](const dds::FrameRef& ref) {
        std::lock_guard<std::mutex> lock(mu);
        if (const std::string e = CheckFrame(ref, a); !e.empty()) {
          error = "frame " + std::to_string(ref.frame.seq) + ": " + e;
          d.Stop();
          return;
        }
        ++good;  // the timer stops the loop once all came (and, auto, the copying reader was dropped)
      },
      [&](const std::string& why) {
        std::lock_guard<std::mutex> lock(mu);
        error = why;
        d.Stop();
      },
      delivery);
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  const bool await_drop = *t == dds::FrameTransport::kAuto && a.expect_path == "zero-copy";
  d.Every(20ms, [&] {
    const bool dropped = !in.copy_reader_active();  // before `mu`: FrameInput's lock comes first
    std::lock_guard<std::mutex> lock(mu);
    if (good >= a.count && (!await_drop || dropped)) d.Stop();
    if (std::chrono::steady_clock::now() > deadline) {
      error = "timeout after " + std::to_string(good) + " frames";
      d.Stop();
    }
  });
  std::printf("sub: ready (%s, delivery %s)\n", a.transport.c_str(), dds::ToString(in.delivery()));
  std::fflush(stdout);
  d.Run();
  const dds::FrameInputStats s = in.stats();
  const bool copy_kept = in.copy_reader_active();
  std::lock_guard<std::mutex> lock(mu);  // after FrameInput's calls: a late handler holds its lock, then this
  std::printf("sub: %d frames verified byte for byte (zero-copy %lu, copied %lu, duplicates %lu, copy reader %s)\n",
              good, static_cast<unsigned long>(s.zero_copy), static_cast<unsigned long>(s.copied),
              static_cast<unsigned long>(s.duplicates), copy_kept ? "kept" : "dropped");
  if (!error.empty()) {
    std::fprintf(stderr, "sub: %s\n", error.c_str());
    return 1;
  }
  if (a.expect_path == "copy" && (s.zero_copy != 0 || s.copied != static_cast<uint64_t>(a.count))) {
    std::fprintf(stderr, "sub: expected every frame by the copying path\n");
    return 1;
  }
  if (a.expect_path == "zero-copy" && (s.zero_copy == 0 || (*t == dds::FrameTransport::kAuto && copy_kept))) {
    std::fprintf(stderr, "sub: expected the zero-copy path (and, auto, the copying reader dropped)\n");
    return 1;
  }
  return 0;
}

}  // namespace

int FramePeerMain(int argc, char** argv) {
  CLI::App app{"zero-copy / copying frame test peer"};
  Args a;
  app.add_option("mode", a.mode, "pub|sub")->required()->check(CLI::IsMember({"pub", "sub"}));
  app.add_option("--transport", a.transport, "sub: copy|zero-copy|auto");
  app.add_option("--width", a.width)->check(CLI::Range(1, 4096));
  app.add_option("--height", a.height)->check(CLI::Range(1, 4096));
  app.add_option("--encoding", a.encoding)->check(CLI::IsMember({"mono8", "mono16"}));
  app.add_option("--count", a.count)->check(CLI::Range(1, 10000));
  app.add_option("--zero-copy-readers", a.zero_copy_readers);
  app.add_option("--copy-readers", a.copy_readers);
  app.add_option("--expect-path", a.expect_path)->check(CLI::IsMember({"zero-copy", "copy"}));
  app.add_option("--profile", a.profile);
  app.add_option("--fill", a.fill, "pub: copy|in-place")->check(CLI::IsMember({"copy", "in-place"}));
  app.add_option("--delivery", a.delivery, "sub: loop|middleware")->check(CLI::IsMember({"loop", "middleware"}));
  CLI11_PARSE(app, argc, argv);
  return a.mode == "pub" ? RunPub(a) : RunSub(a);
}

}  // namespace semvs

int main(int argc, char** argv) { return semvs::FramePeerMain(argc, argv); }
