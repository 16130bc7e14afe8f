// `semvs selftest`: checks a running rig (a lab's own deployment, or the
// simulated services) from the outside, over DDS, as any client sees it:
//   discovery      the expected services' health writers are on the domain;
//   health <name>  each is ACTIVE and not in ERROR;
//   grab           one frame from imaging, decoded and of a sane size;
//   stage round trip  a small relative move in x and back (asks on the terminal
//                  first unless --yes; without a terminal and without --yes it
//                  does not move and the check is skipped), DONE both ways, back
//                  at the start pose within 1 um;
//   calibration    a valid calibration result is published (transient local).
// Prints a pass/fail table (or --json). Exit: 0 all pass, 1 a check failed,
// 3 none failed but one was skipped, 2 bad options.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <iostream>
#include <sstream>

#include "selftest_report.h"
#include "semvs/cli/command.h"
#include "semvs/common/frame.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/health.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"

namespace semvs::selftest {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

struct Options {
  uint32_t domain = 0;
  std::string profile = "semvs_loopback";
  std::vector<std::string> services = {"stage", "imaging", "calibration"};
  double timeout_s = 10;
  double move_um = 10;
  uint32_t device_id = 0;
  bool yes = false;
  bool json = false;
};

struct Context {
  const Options& options;
  dds::Participant& participant;
  dds::HealthMonitor& health;
  std::chrono::milliseconds timeout() const { return std::chrono::milliseconds(static_cast<int64_t>(options.timeout_s * 1e3)); }
};

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

Check Make(const std::string& name, Outcome o, const std::string& detail, Clock::time_point t0) {
  return Check{name, o, detail, MsSince(t0)};
}

Check CheckDiscovery(Context& c) {
  const auto t0 = Clock::now();
  const auto deadline = t0 + c.timeout();
  std::vector<std::string> seen, missing;
  while (true) {
    seen.clear();
    missing.clear();
    auto snap = c.health.Snapshot();
    for (const std::string& s : c.options.services) (snap.count(s) && snap[s].alive ? seen : missing).push_back(s);
    if (missing.empty() || Clock::now() >= deadline) break;
    c.health.WaitForChange(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
  }
  std::string detail = "domain " + std::to_string(c.options.domain) + ": " + std::to_string(seen.size()) + " of " +
                       std::to_string(c.options.services.size()) + " services";
  for (size_t i = 0; i < missing.size(); ++i) detail += (i ? ", " : "; missing: ") + missing[i];
  return Make("discovery", missing.empty() ? Outcome::kPass : Outcome::kFail, detail, t0);
}

Check CheckHealth(Context& c, const std::string& service) {
  const auto t0 = Clock::now();
  const std::string name = "health " + service;
  auto snap = c.health.Snapshot();
  if (!snap.count(service))
    return Make(name, Outcome::kFail, "no health sample (not running, or another domain/profile?)", t0);
  const dds::ServiceHealth& h = snap[service];
  const std::string said = h.last.message().empty() ? "" : ": " + h.last.message();
  if (!h.alive) return Make(name, Outcome::kFail, "its health writer is not alive (process gone?)" + said, t0);
  if (h.last.lifecycle() != msg::LIFECYCLE_ACTIVE)
    return Make(name, Outcome::kFail, std::string("lifecycle ") + dds::ToString(h.last.lifecycle()) + said, t0);
  if (h.last.level() == msg::HEALTH_ERROR || h.last.level() == msg::HEALTH_STARTING ||
      h.last.level() == msg::HEALTH_STOPPING)
    return Make(name, Outcome::kFail, std::string(dds::ToString(h.last.level())) + said, t0);
  return Make(name, Outcome::kPass,
              std::string("active, ") + dds::ToString(h.last.level()) + " (pid " + std::to_string(h.last.pid()) + " on " +
                  std::string(h.last.host().c_str()) + ")" + said,
              t0);
}

Check CheckGrab(Context& c) {
  const auto t0 = Clock::now();
  auto frames = c.participant.MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  if (!frames->WaitForMatch(1, c.timeout())) return Make("grab", Outcome::kFail, "no frame publisher matched", t0);
  dds::Client<msg::GrabRequest, msg::ColumnReply> client(c.participant, dds::topics::kImagingGrab);
  msg::GrabRequest req;
  req.count(1);
  uint64_t id = 0;
  const Result<msg::ColumnReply> r = client.Call(req, c.timeout(), &id);
  if (!r.ok()) return Make("grab", Outcome::kFail, "grab request: " + r.status().ToString(), t0);
  const auto deadline = Clock::now() + c.timeout() +
                        std::chrono::milliseconds(static_cast<int64_t>(2000 * r->state().frame_time_s()));
  msg::Frame f;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0 || !frames->WaitTake(&f, left))
      return Make("grab", Outcome::kFail, "the frame of grab " + std::to_string(id) + " did not arrive", t0);
    if (f.request_id() == id) break;
  }
  const Result<Frame> decoded = dds::FromMsg(f);
  if (!decoded.ok()) return Make("grab", Outcome::kFail, "bad frame: " + decoded.status().ToString(), t0);
  std::ostringstream d;
  d << f.width() << "x" << f.height() << " " << f.encoding() << ", " << f.pixel_size_um() << " um/px, stage pose "
    << (f.stage_pose_known() ? "known" : "unknown");
  const bool sane = f.width() >= 8 && f.height() >= 8;
  return Make("grab", sane ? Outcome::kPass : Outcome::kFail, d.str(), t0);
}

// Whether the user allows the move: --yes, or "y" typed on the terminal.
// Without a terminal and without --yes: never.
bool MayMove(const Options& o, std::string* why) {
  if (o.yes) return true;
  if (!::isatty(STDIN_FILENO)) {
    *why = "not run: no terminal to confirm on and no --yes (it would move the stage " + std::to_string(o.move_um) +
           " um in x and back)";
    return false;
  }
  std::fprintf(stderr, "selftest: move the stage +%g um in x and back? [y/N] ", o.move_um);
  std::string answer;
  std::getline(std::cin, answer);
  if (answer == "y" || answer == "Y" || answer == "yes") return true;
  *why = "not run: declined on the terminal";
  return false;
}

struct StageProbe {
  explicit StageProbe(Context& c)
      : state(c.participant.MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState)),
        stop(c.participant.MakeWriter<msg::StageStop>(dds::topics::kStageStop, dds::qos::kCommand)),
        client(c.participant, dds::topics::kStageCommand) {}
  // The next state sample of `device` that satisfies pred (nullopt on timeout).
  std::optional<msg::StageState> Next(uint32_t device, std::chrono::milliseconds timeout,
                                      const std::function<bool(const msg::StageState&)>& pred) {
    const auto deadline = Clock::now() + timeout;
    msg::StageState s;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0 || !state->WaitTake(&s, left)) return std::nullopt;
      if (s.device_id() == device && pred(s)) return s;
    }
  }
  // A relative x move, waited for; "" when DONE, else why not. `*id`: its request id.
  std::string MoveX(double dx_um, std::chrono::milliseconds timeout, uint64_t* id) {
    msg::StageCommand cmd;
    cmd.kind(msg::STAGE_MOVE_RELATIVE);
    cmd.target(dds::ToMsg(Pose6{dx_um, 0, 0, 0, 0, 0}));
    auto accepted = client.Call(cmd, timeout, id);
    if (!accepted.ok()) return "move " + std::to_string(dx_um) + " um: " + accepted.status().ToString();
    auto done = client.WaitReply(*id, timeout + 30s);
    if (!done.ok()) return "move " + std::to_string(dx_um) + " um: " + done.status().ToString();
    if (done->phase() != msg::STAGE_REPLY_DONE) return "move " + std::to_string(dx_um) + " um: " + done->status().message();
    return "";
  }
  std::unique_ptr<dds::Reader<msg::StageState>> state;
  std::unique_ptr<dds::Writer<msg::StageStop>> stop;
  dds::Client<msg::StageCommand, msg::StageReply> client;
};

Check CheckStageRoundTrip(Context& c) {
  const auto t0 = Clock::now();
  const char* name = "stage round trip";
  StageProbe probe(c);
  auto start = probe.Next(c.options.device_id, c.timeout(), [](const msg::StageState&) { return true; });
  if (!start) return Make(name, Outcome::kFail, "no stage state on the domain", t0);
  if (start->motion() == msg::MOTION_FAULT) return Make(name, Outcome::kFail, "stage in fault: " + start->fault(), t0);
  std::string why;
  if (!MayMove(c.options, &why)) return Make(name, Outcome::kSkip, why, t0);
  const auto t_move = Clock::now();
  uint64_t id = 0;
  std::string err = probe.MoveX(c.options.move_um, c.timeout(), &id);
  if (err.empty()) err = probe.MoveX(-c.options.move_um, c.timeout(), &id);
  if (!err.empty()) {
    msg::StageStop stop;
    stop.device_id(c.options.device_id);
    stop.reason("selftest: round trip failed");
    probe.stop->Write(stop);
    return Make(name, Outcome::kFail, err, t0);
  }
  // The state after the move back (its request id is the stage's last command).
  auto end = probe.Next(c.options.device_id, c.timeout(), [&](const msg::StageState& s) {
    return s.motion() == msg::MOTION_SETTLED && s.last_command_id() == id;
  });
  if (!end) return Make(name, Outcome::kFail, "no settled state after the moves", t0);
  const Pose6 a = dds::FromMsg(start->pose()), b = dds::FromMsg(end->pose());
  const double dp_um = std::max({std::abs(a.x_um - b.x_um), std::abs(a.y_um - b.y_um), std::abs(a.z_um - b.z_um)});
  char buf[200];
  std::snprintf(buf, sizeof buf, "+%g um in x and back in %.0f ms; back within %.3f um of the start", c.options.move_um,
                MsSince(t_move), dp_um);
  return Make(name, dp_um <= 1.0 ? Outcome::kPass : Outcome::kFail, buf, t0);
}

Check CheckCalibration(Context& c) {
  const auto t0 = Clock::now();
  auto reader = c.participant.MakeReader<msg::CalibrationResult>(dds::topics::kCalibrationResult, dds::qos::kState);
  msg::CalibrationResult r;
  if (!reader->WaitTake(&r, c.timeout()))
    return Make("calibration", Outcome::kFail,
                "no calibration result on the domain (run a calibration: semvs calibrate, or the calibration service)",
                t0);
  if (!r.valid()) return Make("calibration", Outcome::kFail, "the published calibration is not valid", t0);
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s model at %gx, px %.4g, rms %.3g px", r.model().c_str(), r.magnification(), r.px(),
                r.rms_px());
  return Make("calibration", Outcome::kPass, buf, t0);
}

bool Expects(const Options& o, const std::string& s) {
  return std::find(o.services.begin(), o.services.end(), s) != o.services.end();
}

std::vector<Check> RunChecks(const Options& o) {
  dds::ParticipantOptions po;
  po.domain_id = o.domain;
  po.profile = o.profile;
  po.name = "semvs-selftest";
  dds::Participant participant(po);
  dds::HealthMonitor health(participant);
  Context c{o, participant, health};
  std::vector<Check> checks = {CheckDiscovery(c)};
  for (const std::string& s : o.services) checks.push_back(CheckHealth(c, s));
  if (Expects(o, "imaging")) checks.push_back(CheckGrab(c));
  if (Expects(o, "stage")) checks.push_back(CheckStageRoundTrip(c));
  if (Expects(o, "calibration")) checks.push_back(CheckCalibration(c));
  return checks;
}

int Run(int argc, char** argv) {
  CLI::App app{"Check a running rig: discovery, health, a grab, a small stage round trip, the calibration",
               "semvs selftest"};
  Options o;
  o.domain = dds::DefaultDomainId();
  app.add_option("--domain", o.domain, "DDS domain id of the rig (default $SEMVS_DOMAIN or 0)");
  app.add_option("--profile", o.profile, "participant profile from deploy/qos/semvs_qos.xml");
  app.add_option("--services", o.services, "services expected on the domain (comma-separated)")->delimiter(',');
  app.add_option("--timeout-s", o.timeout_s, "wait per check")->check(CLI::Range(0.1, 600.0));
  app.add_option("--move-um", o.move_um, "stage round trip: x move (um), then back")->check(CLI::Range(0.001, 100.0));
  app.add_option("--device", o.device_id, "stage device id");
  app.add_flag("--yes", o.yes, "move the stage without asking");
  app.add_flag("--json", o.json, "print JSON only");
  CLI11_PARSE(app, argc, argv);
  if (o.services.empty()) {
    std::fprintf(stderr, "semvs selftest: --services must name at least one service\n");
    return 2;
  }
  const std::vector<Check> checks = RunChecks(o);
  std::cout << (o.json ? ToJson(checks) + "\n" : ToTable(checks)) << std::flush;
  return ExitCode(checks);
}

}  // namespace
}  // namespace semvs::selftest

SEMVS_CLI_COMMAND("selftest", "check a running rig: discovery, health, grab, stage round trip, calibration (--json)",
                  semvs::selftest::Run);
