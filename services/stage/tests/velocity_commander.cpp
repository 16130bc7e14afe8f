// semvs_stage_test_commander: a stand-in for a servo loop. Sends a velocity
// twist to the stage and renews it every --period-ms until it is killed;
// prints "renewing" once the first command is accepted. The service-level
// test kills it (SIGKILL) and measures how fast the stage stops.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <thread>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"

int main(int argc, char** argv) {
  using namespace std::chrono_literals;
  CLI::App app{"velocity commander for the stage service tests"};
  double vx_um_s = 100, timeout_s = 0.3;
  int period_ms = 50;
  app.add_option("--vx", vx_um_s, "x velocity, um/s");
  app.add_option("--timeout-s", timeout_s, "watchdog timeout of each command");
  app.add_option("--period-ms", period_ms, "renewal period");
  CLI11_PARSE(app, argc, argv);

  semvs::dds::ParticipantOptions o;
  o.domain_id = semvs::dds::DefaultDomainId();
  o.name = "semvs-stage-test-commander";
  semvs::dds::Participant p(o);
  semvs::dds::Client<semvs::msg::StageCommand, semvs::msg::StageReply> client(p, semvs::dds::topics::kStageCommand);
  semvs::msg::StageCommand req;
  req.kind(semvs::msg::STAGE_VELOCITY);
  semvs::Twist6 twist = semvs::Twist6::Zero();
  twist[0] = vx_um_s;
  req.twist(semvs::dds::ToMsgTwist(twist));
  req.timeout_s(timeout_s);
  bool announced = false;
  // Renewal pacing is the point of this program (a servo loop's period), not synchronisation.
  for (auto next = std::chrono::steady_clock::now();;) {
    const auto reply = client.Call(req, 10s);
    if (!reply.ok()) {
      std::fprintf(stderr, "commander: %s\n", reply.status().ToString().c_str());
      return 1;
    }
    if (!announced) {
      std::printf("renewing\n");
      std::fflush(stdout);
      announced = true;
    }
    next += std::chrono::milliseconds(period_ms);
    std::this_thread::sleep_until(next);
  }
}
