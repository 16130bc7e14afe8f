// `semvs stage state|move|stop`: talks to the running stage service over DDS
// (domain $SEMVS_DOMAIN or --domain, loopback profile unless --profile).
//   semvs stage state [--json]
//   semvs stage move --abs|--rel x_um,y_um,z_um,rx_deg,ry_deg,rz_deg [--wait] [--timeout-s T]
//   semvs stage stop [--reason TEXT]
// Exit codes: 0 ok; 2 bad input; 3 refused by the stage; 4 aborted (stop,
// fault, superseded) while waiting; 5 no stage service answered in time.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>

#include "semvs/cli/command.h"
#include "semvs/common/pose.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "service/stage_msg.h"

namespace semvs::stage {
namespace {

enum CliExit : int { kOk = 0, kUsage = 2, kRefusedExit = 3, kAbortedExit = 4, kNoService = 5 };

struct Connection {
  uint32_t domain = 0;
  std::string profile = "semvs_loopback";
  uint32_t device_id = 0;
  double connect_s = 5.0;

  void AddTo(CLI::App& app) {
    domain = dds::DefaultDomainId();
    app.add_option("--domain", domain, "DDS domain id (default $SEMVS_DOMAIN or 0)");
    app.add_option("--profile", profile, "participant profile from deploy/qos/semvs_qos.xml");
    app.add_option("--device", device_id, "stage device id");
    app.add_option("--connect-timeout-s", connect_s, "how long to wait for the stage service")
        ->check(CLI::Range(0.1, 600.0));
  }
  std::unique_ptr<dds::Participant> Open(const std::string& role) const {
    dds::ParticipantOptions o;
    o.domain_id = domain;
    o.profile = profile;
    o.name = "semvs-cli-stage-" + role;
    return std::make_unique<dds::Participant>(o);
  }
  std::chrono::milliseconds connect() const {
    return std::chrono::milliseconds(static_cast<int64_t>(connect_s * 1000));
  }
};

int RunState(Connection& c, bool json) {
  auto p = c.Open("state");
  auto reader = p->MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  msg::StageState s;
  const auto deadline = std::chrono::steady_clock::now() + c.connect();
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0 || !reader->WaitTake(&s, left)) {
      std::fprintf(stderr, "semvs stage state: no stage state on domain %u within %.1f s (is semvs-stage running?)\n",
                   c.domain, c.connect_s);
      return kNoService;
    }
    if (s.device_id() == c.device_id) break;
  }
  std::cout << (json ? StateToJson(s) : StateToText(s)) << std::endl;
  return kOk;
}

int RunMove(Connection& c, const std::string& abs, const std::string& rel, bool wait, double timeout_s) {
  const bool relative = !rel.empty();
  const Pose6 pose = Pose6::ParseCliDegrees(relative ? rel : abs);  // InputError -> exit 2
  auto p = c.Open("move");
  dds::Client<msg::StageCommand, msg::StageReply> client(*p, dds::topics::kStageCommand);
  msg::StageCommand req;
  req.kind(relative ? msg::STAGE_MOVE_RELATIVE : msg::STAGE_MOVE_ABSOLUTE);
  req.target(dds::ToMsg(pose));
  uint64_t id = 0;
  const Result<msg::StageReply> first = client.Call(req, c.connect(), &id);
  if (!first.ok()) {
    if (first.status().code() == StatusCode::kRefused) {
      std::fprintf(stderr, "semvs stage move: %s\n", first.status().message().c_str());
      return kRefusedExit;
    }
    std::fprintf(stderr, "semvs stage move: %s\n", first.status().ToString().c_str());
    return kNoService;
  }
  std::printf("accepted: request %llu, %s move to %s\n", static_cast<unsigned long long>(id),
              relative ? "relative" : "absolute", pose.ToStringDegrees().c_str());
  if (!wait) return kOk;
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  const Result<msg::StageReply> last = client.WaitReply(id, timeout);
  if (!last.ok()) {
    std::fprintf(stderr, "semvs stage move: %s\n", last.status().ToString().c_str());
    return kNoService;
  }
  const Pose6 at = dds::FromMsg(last->pose());
  if (last->phase() != msg::STAGE_REPLY_DONE) {
    std::fprintf(stderr, "semvs stage move: %s: %s (at %s)\n", ToString(last->phase()),
                 last->status().message().c_str(), at.ToStringDegrees().c_str());
    return kAbortedExit;
  }
  std::printf("settled at %s\n", at.ToStringDegrees().c_str());
  return kOk;
}

int RunStop(Connection& c, const std::string& reason) {
  auto p = c.Open("stop");
  auto writer = p->MakeWriter<msg::StageStop>(dds::topics::kStageStop, dds::qos::kCommand);
  if (!writer->WaitForMatch(1, c.connect())) {
    std::fprintf(stderr, "semvs stage stop: no stage service on domain %u within %.1f s\n", c.domain, c.connect_s);
    return kNoService;
  }
  msg::StageStop m;
  m.device_id(c.device_id);
  m.header().stamp(dds::NowTime());
  m.reason(reason);
  writer->Write(m);
  if (!writer->WaitForAcknowledgments(c.connect())) {
    std::fprintf(stderr, "semvs stage stop: sent, but the stage did not acknowledge it\n");
    return kNoService;
  }
  std::printf("stop sent\n");
  return kOk;
}

int RunStage(int argc, char** argv) {
  CLI::App app{"the stage: read its state, move it, stop it (talks to semvs-stage over DDS)"};
  app.require_subcommand(1);
  Connection conn;
  conn.AddTo(app);

  bool json = false;
  CLI::App* state = app.add_subcommand("state", "print the stage state once");
  state->add_flag("--json", json, "JSON: pose {x_um..rz_deg}, velocity, motion, last_command_id, fault");

  std::string abs, rel;
  bool wait = false;
  double timeout_s = 120;
  CLI::App* move = app.add_subcommand("move", "move to an absolute pose or by a relative increment");
  auto* abs_opt = move->add_option("--abs", abs, "absolute pose x_um,y_um,z_um,rx_deg,ry_deg,rz_deg");
  auto* rel_opt = move->add_option("--rel", rel, "increment x_um,y_um,z_um,rx_deg,ry_deg,rz_deg");
  abs_opt->excludes(rel_opt);
  move->add_flag("--wait", wait, "wait until the move is done (settled) or aborted");
  move->add_option("--timeout-s", timeout_s, "how long --wait waits")->check(CLI::Range(0.1, 3600.0));

  std::string reason = "semvs stage stop";
  CLI::App* stop = app.add_subcommand("stop", "halt the stage at once");
  stop->add_option("--reason", reason, "reason logged by the stage");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kOk : kUsage;
  }
  if (*state) return RunState(conn, json);
  if (*move) {
    if (abs.empty() == rel.empty()) {
      std::fprintf(stderr, "semvs stage move: give exactly one of --abs or --rel\n");
      return kUsage;
    }
    return RunMove(conn, abs, rel, wait, timeout_s);
  }
  return RunStop(conn, reason);
}

}  // namespace
}  // namespace semvs::stage

SEMVS_CLI_COMMAND("stage", "the stage: state [--json], move --abs|--rel POSE [--wait], stop",
                  semvs::stage::RunStage);
