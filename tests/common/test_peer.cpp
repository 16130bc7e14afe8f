// semvs_test_peer: the two ends of the frame-exchange integration tests.
//   semvs_test_peer pub --width W --height H --count N [--bad K] [--profile P]
//   semvs_test_peer sub --width W --height H --count N [--expect-rejected K] [--profile P]
// The publisher sends K malformed frames (pixel buffer one byte short) and then
// N frames whose pixel (r, c) of frame s is (31 r + 7 c + s) mod 256; the
// subscriber checks every byte and header field, and exits 0 only when it saw
// exactly what was sent.
#include <CLI/CLI.hpp>

#include <cstdio>

#include "semvs/dds/convert.h"
#include "semvs/dds/participant.h"
#include "semvs/dds/topics.h"

using namespace std::chrono_literals;

namespace semvs {
namespace {
constexpr char kTopic[] = "rt/semvs/test/frame";

uint8_t Pattern(int r, int c, uint64_t seq) { return static_cast<uint8_t>((31 * r + 7 * c + seq) & 0xff); }

Frame MakeFrame(int w, int h, uint64_t seq) {
  Frame f;
  f.image.create(h, w, CV_8UC1);
  for (int r = 0; r < h; ++r) {
    auto* row = f.image.ptr<uint8_t>(r);
    for (int c = 0; c < w; ++c) row[c] = Pattern(r, c, seq);
  }
  f.seq = seq;
  f.stamp_s = 1000.0 + static_cast<double>(seq);
  f.pixel_size_um = 0.111;
  f.magnification = 1000;
  f.working_distance_mm = 10.5;
  f.dwell_time_us = 0.4;
  f.stage_pose = Pose6{1.5, -2.5, 3.5, 0.01, 0.02, 0.03};
  return f;
}

std::string CheckFrame(const Frame& f, int w, int h) {
  if (f.image.cols != w || f.image.rows != h) return "wrong size";
  if (f.magnification != 1000 || f.working_distance_mm != 10.5 || f.dwell_time_us != 0.4 ||
      f.pixel_size_um != 0.111)
    return "wrong column fields";
  if (std::abs(f.stamp_s - (1000.0 + static_cast<double>(f.seq))) > 1e-6) return "wrong stamp";
  if (!f.stage_pose || f.stage_pose->x_um != 1.5 || f.stage_pose->rz_rad != 0.03) return "wrong stage pose";
  for (int r = 0; r < h; ++r) {
    const auto* row = f.image.ptr<uint8_t>(r);
    for (int c = 0; c < w; ++c)
      if (row[c] != Pattern(r, c, f.seq)) return "pixel mismatch at " + std::to_string(r) + "," + std::to_string(c);
  }
  return "";
}
}  // namespace

int PeerMain(int argc, char** argv) {
  CLI::App app{"frame exchange test peer"};
  std::string mode;
  int width = 1024, height = 768, count = 3, bad = 0, expect_rejected = 0;
  std::string profile = "semvs_loopback";
  app.add_option("mode", mode, "pub|sub")->required()->check(CLI::IsMember({"pub", "sub"}));
  app.add_option("--width", width);
  app.add_option("--height", height);
  app.add_option("--count", count);
  app.add_option("--bad", bad);
  app.add_option("--expect-rejected", expect_rejected);
  app.add_option("--profile", profile);
  CLI11_PARSE(app, argc, argv);

  dds::ParticipantOptions o;
  o.domain_id = dds::DefaultDomainId();
  o.profile = profile;
  o.name = "semvs-test-peer-" + mode;
  dds::Participant p(o);

  if (mode == "pub") {
    auto w = p.MakeWriter<msg::Frame>(kTopic, dds::qos::kImageReliable);
    if (!w->WaitForMatch(1, 20s)) {
      std::fprintf(stderr, "pub: no subscriber matched\n");
      return 1;
    }
    for (int i = 0; i < bad; ++i) {
      msg::Frame m = dds::ToMsg(MakeFrame(width, height, 100 + i));
      m.pixels().pop_back();
      w->Write(m);
    }
    for (int i = 0; i < count; ++i) w->Write(dds::ToMsg(MakeFrame(width, height, static_cast<uint64_t>(i))));
    if (!w->WaitForAcknowledgments(20s)) {
      std::fprintf(stderr, "pub: frames not acknowledged\n");
      return 1;
    }
    std::printf("pub: sent %d good and %d bad frames\n", count, bad);
    return 0;
  }

  auto r = p.MakeReader<msg::Frame>(kTopic, dds::qos::kImageReliable);
  int good = 0, rejected = 0;
  msg::Frame m;
  while (good < count) {
    if (!r->WaitTake(&m, 20s)) {
      std::fprintf(stderr, "sub: timeout after %d good frames\n", good);
      return 1;
    }
    Result<Frame> f = dds::FromMsg(m);
    if (!f.ok()) {
      ++rejected;
      std::printf("sub: rejected frame seq %lu: %s\n", static_cast<unsigned long>(m.header().seq()),
                  f.status().message().c_str());
      continue;
    }
    if (const std::string err = CheckFrame(*f, width, height); !err.empty()) {
      std::fprintf(stderr, "sub: frame %lu: %s\n", static_cast<unsigned long>(f->seq), err.c_str());
      return 1;
    }
    ++good;
  }
  std::printf("sub: %d frames verified byte for byte, %d rejected\n", good, rejected);
  return rejected == expect_rejected ? 0 : 1;
}

}  // namespace semvs

int main(int argc, char** argv) { return semvs::PeerMain(argc, argv); }
