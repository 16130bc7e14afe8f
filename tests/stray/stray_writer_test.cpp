// "Readers trust only their bound writer" (issue 19): a stray participant
// (semvs_stray_peer, a separate process) publishes grey frames under the
// supervisor's grab ids, servo outputs that would throw the stage off, stage
// states 400 um away and Health claiming a stopped service alive and a fine
// one broken, while a positioning run goes on. The run converges, the reply
// counts what was ignored, and neither the health monitor nor `semvs status`
// is fooled.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <regex>
#include <string>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using SupClient = dds::Client<msg::SupervisorRequest, msg::SupervisorReply>;

Result<msg::SupervisorReply> RunToEnd(SupClient& c, const msg::SupervisorRequest& req, std::chrono::seconds timeout) {
  uint64_t id = 0;
  auto r = c.Call(req, 20s, &id);
  while (r.ok() && r->status().code() == msg::REPLY_ACCEPTED) r = c.WaitReply(id, timeout);
  return r;
}

// The last "stray: frames=..." counters the peer printed (0 when none yet).
uint64_t StrayCount(const Process& p, const std::string& key) {
  const std::string log = p.Log();
  const std::regex re(key + "=([0-9]+)");
  uint64_t n = 0;
  for (auto it = std::sregex_iterator(log.begin(), log.end(), re); it != std::sregex_iterator(); ++it)
    n = std::stoull((*it)[1].str());
  return n;
}

// Waits (polling the peer's own 200 ms report) until `key` >= at_least.
bool WaitStray(Process& p, const std::string& key, uint64_t at_least, std::chrono::seconds timeout) {
  const auto deadline = dds::Clock::now() + timeout;
  while (dds::Clock::now() < deadline) {
    if (StrayCount(p, key) >= at_least) return true;
    if (!p.Running()) return false;
    p.Wait(200ms);  // returns early only if it exits
  }
  return StrayCount(p, key) >= at_least;
}

nlohmann::json StatusJson(ServiceTest& t) {
  Process& st = t.StartExecutable("status", BinDir() + "/semvs", {"status", "--json", "--listen-ms", "3000"});
  EXPECT_EQ(st.Wait(60s), 0) << st.Log();
  const std::string log = st.Log();
  const auto a = log.find('{'), b = log.rfind('}');
  if (a == std::string::npos || b == std::string::npos) return {};
  return nlohmann::json::parse(log.substr(a, b - a + 1), nullptr, false);
}

TEST(StrayWriter, FakeFramesOutputsStatesAndHealthChangeNothing) {
  ServiceTest t;
  for (const char* s : {"stage", "imaging", "dfd", "servo"}) {
    std::vector<std::string> args;
    if (std::string(s) == "imaging") args = {"--scenario", "thesis-sem-1000x"};
    Process& p = t.Start(s, args);
    ASSERT_TRUE(t.WaitHealthy(s, 90s)) << p.Log();
  }
  Process& sup = t.Start("supervisor", {"--set", "report_dir=" + t.log_dir(), "--set", "max_iterations=120"});
  ASSERT_TRUE(t.WaitHealthy("supervisor", 90s)) << sup.Log();
  SupClient c(t.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest teach;
  teach.kind(msg::SUP_TEACH);
  auto taught = RunToEnd(c, teach, 300s);
  ASSERT_TRUE(taught.ok()) << taught.status().ToString() << sup.Log();

  Process& stray = t.StartExecutable("stray", BinDir() + "/semvs_stray_peer");
  // The stray is on the domain and its health has reached (and been refused by) the test's monitor.
  ASSERT_TRUE(WaitStray(stray, "health", 4, 60s)) << stray.Log();
  const auto deadline = dds::Clock::now() + 60s;
  while (t.health().ignored_samples() == 0 && dds::Clock::now() < deadline) t.health().WaitForChange(1s);
  ASSERT_GT(t.health().ignored_samples(), 0u);

  msg::SupervisorRequest req;
  req.kind(msg::SUP_POSITION);
  req.move_to_start(true);
  req.start_offset(dds::ToMsg(Pose6{3, -2, 20, 0, 0, 1.0 * kDegToRad}));
  auto pos = RunToEnd(c, req, 600s);
  ASSERT_TRUE(pos.ok()) << pos.status().ToString() << "\n" << stray.Log();
  EXPECT_TRUE(pos->converged()) << pos->status().message();
  const Pose6 e = dds::FromMsg(pos->final_error());
  EXPECT_LT(std::abs(e.x_um), 0.2);
  EXPECT_LT(std::abs(e.y_um), 0.2);
  EXPECT_LT(std::abs(e.z_um), 5.0);
  EXPECT_LT(std::abs(e.rz_rad), 0.01 * kDegToRad);
  std::printf("reply: %s\n", pos->status().message().c_str());

  // The stray did answer the run's grabs and frames; the supervisor counted and ignored them.
  EXPECT_GT(StrayCount(stray, "grabs"), 0u) << stray.Log();
  EXPECT_GT(StrayCount(stray, "real_frames"), 0u) << stray.Log();
  const std::string& m = pos->status().message();
  EXPECT_NE(m.find("[ignored: "), std::string::npos) << m;
  EXPECT_NE(m.find("imaging frames: "), std::string::npos) << m;
  EXPECT_NE(m.find("servo outputs: "), std::string::npos) << m;
  // Step mode reads the pose from the move replies; the stage states the
  // stray sends go to imaging (which renders at the stage's pose: the run
  // converging shows it kept to the real stage) — it logged the ignored ones.
  EXPECT_NE(t.Find("imaging")->Log().find("stage states: ignored"), std::string::npos);

  // Health: the fine servo stays fine, the stopped autofocus stays unknown.
  EXPECT_TRUE(t.health().IsHealthy("servo"));
  EXPECT_FALSE(t.health().IsHealthy("autofocus"));
  const nlohmann::json st = StatusJson(t);
  ASSERT_TRUE(st.is_object()) << "semvs status --json gave no JSON";
  EXPECT_GT(st.value("ignored_health_samples", 0u), 0u) << st.dump();
  bool servo_ok = false;
  for (const auto& s : st["services"]) {
    if (s["name"] == "autofocus") EXPECT_FALSE(s["alive"].get<bool>()) << st.dump();
    if (s["name"] == "servo") servo_ok = s["alive"].get<bool>() && s["health"] == "ok";
  }
  EXPECT_TRUE(servo_ok) << st.dump();
  EXPECT_EQ(stray.Stop(), 0) << stray.Log();
}

}  // namespace
}  // namespace semvs::testing
