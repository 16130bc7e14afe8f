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

int RunImaging(int argc, char** argv) {
  CLI::App app{"Talk to the running imaging service (semvs-imaging)."};
  app.require_subcommand(1);
  app.fallthrough();  // --domain etc. may follow the subcommand
  uint32_t domain = dds::DefaultDomainId();
  std::string profile = "semvs_loopback";
  double connect_s = 5.0;
  app.add_option("--domain", domain, "DDS domain id (default $SEMVS_DOMAIN or 0)");
  app.add_option("--profile", profile, "participant profile");
  app.add_option("--connect-timeout-s", connect_s, "how long to wait for the service")->check(CLI::Range(0.1, 600.0));
  bool json = false;
  auto* state_cmd = app.add_subcommand("state", "print the column state");
  state_cmd->add_flag("--json", json, "JSON output");
  std::optional<double> wd, mag, dwell, avg;
  std::string streaming;
  auto* set_cmd = app.add_subcommand("set", "change column settings (validated by the service)");
  set_cmd->add_option("--wd-mm", wd, "working distance (mm)");
  set_cmd->add_option("--magnification", mag, "magnification (x)");
  set_cmd->add_option("--dwell-us", dwell, "dwell time per pixel (us)");
  set_cmd->add_option("--averaging", avg, "frame averaging (frames)");
  set_cmd->add_option("--streaming", streaming, "on | off")->check(CLI::IsMember({"on", "off"}));
  std::string out;
  uint32_t count = 1;
  auto* grab_cmd = app.add_subcommand("grab", "grab frame(s) at the current stage pose to PNG");
  grab_cmd->add_option("--out", out, "output PNG (with --count > 1: FILE_<i>.png)")->required();
  grab_cmd->add_option("--count", count, "frames")->check(CLI::Range(1u, 1000u));
  CLI11_PARSE(app, argc, argv);

  const auto connect = std::chrono::milliseconds(static_cast<int64_t>(connect_s * 1000));
  dds::ParticipantOptions po;
  po.domain_id = domain;
  po.profile = profile;
  po.name = "semvs-cli-imaging";
  try {
    dds::Participant p(po);
    if (state_cmd->parsed()) {
      auto reader = p.MakeReader<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
      msg::ColumnState s;
      if (!reader->WaitTake(&s, connect)) {
        std::fprintf(stderr, "semvs imaging state: no column state on domain %u within %.1f s (is semvs-imaging running?)\n",
                     domain, connect_s);
        return kNoService;
      }
      std::cout << (json ? StateToJson(s) : StateToText(s)) << std::endl;
      return kOk;
    }
    if (set_cmd->parsed()) {
      std::vector<std::pair<msg::ColumnCommandKind, double>> cmds;
      if (wd) cmds.emplace_back(msg::COLUMN_SET_WORKING_DISTANCE, *wd);
      if (mag) cmds.emplace_back(msg::COLUMN_SET_MAGNIFICATION, *mag);
      if (dwell) cmds.emplace_back(msg::COLUMN_SET_DWELL_TIME, *dwell);
      if (avg) cmds.emplace_back(msg::COLUMN_SET_AVERAGING, *avg);
      if (!streaming.empty()) cmds.emplace_back(msg::COLUMN_SET_STREAMING, streaming == "on" ? 1.0 : 0.0);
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
        const Result<msg::ColumnReply> r = client.Call(c, connect);
        if (!r.ok()) {
          std::fprintf(stderr, "semvs imaging set: %s\n", r.status().ToString().c_str());
          return r.status().code() == StatusCode::kTimeout ? kNoService : kRefusedExit;
        }
        last = r->state();
      }
      std::cout << StateToText(last) << std::endl;
      return kOk;
    }
    // grab
    auto frames = p.MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    if (!frames->WaitForMatch(1, connect)) {
      std::fprintf(stderr, "semvs imaging grab: no imaging service on domain %u within %.1f s\n", domain, connect_s);
      return kNoService;
    }
    dds::Client<msg::GrabRequest, msg::ColumnReply> client(p, dds::topics::kImagingGrab);
    msg::GrabRequest req;
    req.count(count);
    uint64_t id = 0;
    const Result<msg::ColumnReply> r = client.Call(req, connect, &id);
    if (!r.ok()) {
      std::fprintf(stderr, "semvs imaging grab: %s\n", r.status().ToString().c_str());
      return r.status().code() == StatusCode::kTimeout ? kNoService : kRefusedExit;
    }
    const double per_frame_s = r->state().frame_time_s();
    for (uint32_t i = 0; i < count;) {
      msg::Frame f;
      const auto timeout = connect + std::chrono::milliseconds(static_cast<int64_t>(2000 * per_frame_s));
      if (!frames->WaitTake(&f, timeout)) {
        std::fprintf(stderr, "semvs imaging grab: frame %u did not arrive\n", i);
        return kNoService;
      }
      if (f.request_id() != id) continue;
      const Result<Frame> decoded = dds::FromMsg(f);
      if (!decoded.ok()) {
        std::fprintf(stderr, "semvs imaging grab: bad frame: %s\n", decoded.status().ToString().c_str());
        return kRefusedExit;
      }
      std::string path = out;
      if (count > 1) {
        const auto dot = out.rfind('.');
        path = out.substr(0, dot) + "_" + std::to_string(i) + (dot == std::string::npos ? "" : out.substr(dot));
      }
      if (!cv::imwrite(path, decoded->image)) {
        std::fprintf(stderr, "semvs imaging grab: cannot write '%s'\n", path.c_str());
        return kUsage;
      }
      std::printf("%s: %ux%u  M=%.0fx  WD=%.4f mm  pixel=%.5f um  stage %s\n", path.c_str(), f.width(), f.height(),
                  f.magnification(), f.working_distance_mm(), f.pixel_size_um(),
                  f.stage_pose_known() ? dds::FromMsg(f.stage_pose()).ToStringDegrees().c_str() : "unknown");
      ++i;
    }
    return kOk;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semvs imaging: %s\n", e.what());
    return kUsage;
  }
}

SEMVS_CLI_COMMAND("imaging", "talk to the imaging service: state, set, grab", RunImaging);

}  // namespace
}  // namespace semvs::imaging
