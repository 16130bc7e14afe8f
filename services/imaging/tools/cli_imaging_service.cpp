// `semvs imaging state|set|grab`: talks to the running imaging service over
// DDS (domain $SEMVS_DOMAIN or --domain).
//   semvs imaging state [--json]
//   semvs imaging set [--wd-mm W] [--magnification M] [--dwell-us D] [--averaging N] [--streaming on|off]
//   semvs imaging grab --out FILE.png [--count N]
// Exit codes: 0 ok; 2 bad input; 3 refused by the service; 5 no service answered in time.
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>

#include "semvs/cli/command.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "service/imaging_msg.h"

namespace semvs::imaging {
namespace {

enum CliExit : int { kOk = 0, kUsage = 2, kRefusedExit = 3, kNoService = 5 };

// The command line: common options and the three subcommands' own.
struct ImagingArgs {
  uint32_t domain = dds::DefaultDomainId();
  std::string profile = "semvs_loopback";
  double connect_s = 5.0;
  bool json = false;                        // state
  std::optional<double> wd, mag, dwell, avg;  // set
  std::string streaming;
  std::string out;                          // grab
  uint32_t count = 1;
  std::chrono::milliseconds Connect() const { return std::chrono::milliseconds(static_cast<int64_t>(connect_s * 1000)); }
};

// `state`: the transient-local column state.
int ShowState(dds::Participant& p, const ImagingArgs& a) {
  auto reader = p.MakeReader<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
  msg::ColumnState s;
  if (!reader->WaitTake(&s, a.Connect())) {
    std::fprintf(stderr, "semvs imaging state: no column state on domain %u within %.1f s (is semvs-imaging running?)\n",
                 a.domain, a.connect_s);
    return kNoService;
  }
  std::cout << (a.json ? StateToJson(s) : StateToText(s)) << std::endl;
  return kOk;
}

// `set`: one column command per given setting, in order; prints the last state.
int SetColumn(dds::Participant& p, const ImagingArgs& a) {
  std::vector<std::pair<msg::ColumnCommandKind, double>> cmds;
  if (a.wd) cmds.emplace_back(msg::COLUMN_SET_WORKING_DISTANCE, *a.wd);
  if (a.mag) cmds.emplace_back(msg::COLUMN_SET_MAGNIFICATION, *a.mag);
  if (a.dwell) cmds.emplace_back(msg::COLUMN_SET_DWELL_TIME, *a.dwell);
  if (a.avg) cmds.emplace_back(msg::COLUMN_SET_AVERAGING, *a.avg);
  if (!a.streaming.empty()) cmds.emplace_back(msg::COLUMN_SET_STREAMING, a.streaming == "on" ? 1.0 : 0.0);
  if (cmds.empty()) {
    std::fprintf(stderr, "semvs imaging set: nothing to set (see --help)\n");
    return kUsage;
  }
  dds::Client<msg::ColumnCommand, msg::ColumnReply> client(p, dds::topics::kImagingCommand);
  msg::ColumnState last;
  for (const auto& [kind, value] : cmds) {
    msg::ColumnCommand c;
    c.kind(kind);
    c.value(value);
    const Result<msg::ColumnReply> r = client.Call(c, a.Connect());
    if (!r.ok()) {
      std::fprintf(stderr, "semvs imaging set: %s\n", r.status().ToString().c_str());
      return r.status().code() == StatusCode::kTimeout ? kNoService : kRefusedExit;
    }
    last = r->state();
  }
  std::cout << StateToText(last) << std::endl;
  return kOk;
}

// The PNG path of frame `i` of `count` (FILE_<i>.png when count > 1).
std::string FramePath(const std::string& out, uint32_t i, uint32_t count) {
  if (count <= 1) return out;
  const auto dot = out.rfind('.');
  return out.substr(0, dot) + "_" + std::to_string(i) + (dot == std::string::npos ? "" : out.substr(dot));
}

// One grabbed frame written to `path`, with a line about it.
int SaveFrame(const msg::Frame& f, const std::string& path) {
  const Result<Frame> decoded = dds::FromMsg(f);
  if (!decoded.ok()) {
    std::fprintf(stderr, "semvs imaging grab: bad frame: %s\n", decoded.status().ToString().c_str());
    return kRefusedExit;
  }
  if (!cv::imwrite(path, decoded->image)) {
    std::fprintf(stderr, "semvs imaging grab: cannot write '%s'\n", path.c_str());
    return kUsage;
  }
  std::printf("%s: %ux%u  M=%.0fx  WD=%.4f mm  pixel=%.5f um  stage %s\n", path.c_str(), f.width(), f.height(),
              f.magnification(), f.working_distance_mm(), f.pixel_size_um(),
              f.stage_pose_known() ? dds::FromMsg(f.stage_pose()).ToStringDegrees().c_str() : "unknown");
  return kOk;
}

// `grab`: a grab request, then its frames (by request id) to PNG.
int Grab(dds::Participant& p, const ImagingArgs& a) {
  auto frames = p.MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  if (!frames->WaitForMatch(1, a.Connect())) {
    std::fprintf(stderr, "semvs imaging grab: no imaging service on domain %u within %.1f s\n", a.domain, a.connect_s);
    return kNoService;
  }
  dds::Client<msg::GrabRequest, msg::ColumnReply> client(p, dds::topics::kImagingGrab);
  msg::GrabRequest req;
  req.count(a.count);
  uint64_t id = 0;
  const Result<msg::ColumnReply> r = client.Call(req, a.Connect(), &id);
  if (!r.ok()) {
    std::fprintf(stderr, "semvs imaging grab: %s\n", r.status().ToString().c_str());
    return r.status().code() == StatusCode::kTimeout ? kNoService : kRefusedExit;
  }
  const double per_frame_s = r->state().frame_time_s();
  for (uint32_t i = 0; i < a.count;) {
    msg::Frame f;
    const auto timeout = a.Connect() + std::chrono::milliseconds(static_cast<int64_t>(2000 * per_frame_s));
    if (!frames->WaitTake(&f, timeout)) {
      std::fprintf(stderr, "semvs imaging grab: frame %u did not arrive\n", i);
      return kNoService;
    }
    if (f.request_id() != id) continue;
    if (const int rc = SaveFrame(f, FramePath(a.out, i, a.count)); rc != kOk) return rc;
    ++i;
  }
  return kOk;
}

int RunImaging(int argc, char** argv) {
  CLI::App app{"Talk to the running imaging service (semvs-imaging)."};
  app.require_subcommand(1);
  app.fallthrough();  // --domain etc. may follow the subcommand
  ImagingArgs a;
  app.add_option("--domain", a.domain, "DDS domain id (default $SEMVS_DOMAIN or 0)");
  app.add_option("--profile", a.profile, "participant profile");
  app.add_option("--connect-timeout-s", a.connect_s, "how long to wait for the service")->check(CLI::Range(0.1, 600.0));
  auto* state_cmd = app.add_subcommand("state", "print the column state");
  state_cmd->add_flag("--json", a.json, "JSON output");
  auto* set_cmd = app.add_subcommand("set", "change column settings (validated by the service)");
  set_cmd->add_option("--wd-mm", a.wd, "working distance (mm)");
  set_cmd->add_option("--magnification", a.mag, "magnification (x)");
  set_cmd->add_option("--dwell-us", a.dwell, "dwell time per pixel (us)");
  set_cmd->add_option("--averaging", a.avg, "frame averaging (frames)");
  set_cmd->add_option("--streaming", a.streaming, "on | off")->check(CLI::IsMember({"on", "off"}));
  auto* grab_cmd = app.add_subcommand("grab", "grab frame(s) at the current stage pose to PNG");
  grab_cmd->add_option("--out", a.out, "output PNG (with --count > 1: FILE_<i>.png)")->required();
  grab_cmd->add_option("--count", a.count, "frames")->check(CLI::Range(1u, 1000u));
  CLI11_PARSE(app, argc, argv);

  dds::ParticipantOptions po;
  po.domain_id = a.domain;
  po.profile = a.profile;
  po.name = "semvs-cli-imaging";
  try {
    dds::Participant p(po);
    if (state_cmd->parsed()) return ShowState(p, a);
    if (set_cmd->parsed()) return SetColumn(p, a);
    return Grab(p, a);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semvs imaging: %s\n", e.what());
    return kUsage;
  }
}

SEMVS_CLI_COMMAND("imaging", "talk to the imaging service: state, set, grab", RunImaging);

}  // namespace
}  // namespace semvs::imaging
