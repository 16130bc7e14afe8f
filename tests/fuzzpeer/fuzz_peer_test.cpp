// A DDS fuzz peer (issue 19, item 5): semvs_fuzz_peer, a separate process,
// publishes random and malformed samples on every topic of topics.h and on
// every request and reply topic — well-typed samples with hostile values and
// raw malformed CDR — while the full pipeline (stage, imaging, dfd, servo,
// supervisor) teaches and runs a POSITION. Asserted: no service crashed (all
// alive, all healthy in the monitor and in `semvs status --json`); the run
// converges within the stray test's bounds, or ends with a named refusal and
// the stage at rest; the stage never left its travel; the peer published on
// every topic; every hostile request that reached a running service was
// refused (none accepted).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <map>
#include <regex>
#include <string>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/dds/writer_binding.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using SupClient = dds::Client<msg::SupervisorRequest, msg::SupervisorReply>;
const char* const kPipeline[] = {"stage", "imaging", "dfd", "servo", "supervisor"};

Result<msg::SupervisorReply> RunToEnd(SupClient& c, const msg::SupervisorRequest& req, std::chrono::seconds timeout) {
  uint64_t id = 0;
  auto r = c.Call(req, 20s, &id);
  while (r.ok() && r->status().code() == msg::REPLY_ACCEPTED) r = c.WaitReply(id, timeout);
  return r;
}

// The last value of `key`=N on each "<prefix> <topic> ..." line of the peer's log.
std::map<std::string, uint64_t> PeerCounts(const std::string& log, const std::string& prefix, const std::string& key) {
  std::map<std::string, uint64_t> out;
  const std::regex re(prefix + " (\\S+) .*\\b" + key + "=([0-9]+)");
  for (auto it = std::sregex_iterator(log.begin(), log.end(), re); it != std::sregex_iterator(); ++it)
    out[(*it)[1].str()] = std::stoull((*it)[2].str());
  return out;
}

// Every topic the peer must cover: topics.h, requests and replies.
std::vector<std::string> AllTopics() {
  namespace t = dds::topics;
  std::vector<std::string> v = {t::kHealth, t::kImagingFrame, t::kImagingFrameZeroCopyS, t::kImagingFrameZeroCopyM,
                                t::kImagingFrameZeroCopyL, t::kImagingImageRaw, t::kImagingState, t::kStageState,
                                t::kStageStop, t::kDfdEstimate, t::kDfdModel, t::kDfdDepthMap, t::kServoOutput,
                                t::kServoDesired, t::kAutofocusProgress, t::kCalibrationResult, t::kCalibrationHandEye,
                                t::kTrackerState, t::kSupervisorStatus};
  for (const char* base : {t::kImagingGrab, t::kImagingCommand, t::kStageCommand, t::kDfdRequest, t::kServoRequest,
                           t::kAutofocusRequest, t::kCalibrationRequest, t::kTrackerRequest, t::kSupervisorRequest}) {
    v.push_back(dds::RequestTopic(base));
    v.push_back(dds::ReplyTopic(base));
  }
  return v;
}

// The stage's own states (the peer's are refused by the binding): the
// largest excursion relative to the travel and the last motion seen.
struct StageWatch {
  explicit StageWatch(ServiceTest& t)
      : binding(t.health(), "stage", "stage states"),
        reader(t.participant(), dds::topics::kStageState, dds::qos::kState) {}
  void Drain() {
    msg::StageState s;
    dds::SampleInfo info;
    while (reader.TakeNext(&s, &info)) {
      if (!info.valid_data || !binding.Accept(info)) continue;
      ++seen;
      const Pose6 p = dds::FromMsg(s.pose());
      const double travel[6] = {6000, 6000, 3000, 8 * kDegToRad, 8 * kDegToRad, 15 * kDegToRad};
      const double v[6] = {p.x_um, p.y_um, p.z_um, p.rx_rad, p.ry_rad, p.rz_rad};
      for (int i = 0; i < 6; ++i) worst = std::max(worst, std::isfinite(v[i]) ? std::abs(v[i]) / travel[i] : 1e9);
      motion = s.motion();
    }
  }
  // Waits (on the reader) until the stage reports itself settled.
  bool WaitSettled(std::chrono::seconds timeout) {
    const auto deadline = dds::Clock::now() + timeout;
    do {
      Drain();
      if (seen > 0 && motion == msg::MOTION_SETTLED) return true;
      reader.raw()->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 200000000));
    } while (dds::Clock::now() < deadline);
    return false;
  }
  dds::WriterBinding binding;
  dds::Reader<msg::StageState> reader;
  uint64_t seen = 0;
  double worst = 0;  // max |pose_i| / travel half-span_i (default travel)
  msg::MotionState motion = msg::MOTION_FAULT;
};

nlohmann::json StatusJson(ServiceTest& t) {
  Process& st = t.StartExecutable("status", BinDir() + "/semvs", {"status", "--json", "--listen-ms", "3000"});
  EXPECT_EQ(st.Wait(60s), 0) << st.Log();
  const std::string log = st.Log();
  const auto a = log.find('{'), b = log.rfind('}');
  if (a == std::string::npos || b == std::string::npos) return {};
  return nlohmann::json::parse(log.substr(a, b - a + 1), nullptr, false);
}

// Waits (polling the peer's 1 s report) until it has written on every topic.
bool WaitCoverage(Process& peer, std::chrono::seconds timeout) {
  const auto deadline = dds::Clock::now() + timeout;
  while (dds::Clock::now() < deadline && peer.Running()) {
    const std::string log = peer.Log();
    const auto typed = PeerCounts(log, "fuzz-topic", "typed"), raw = PeerCounts(log, "fuzz-topic", "raw");
    bool all = true;
    for (const auto& topic : AllTopics())
      all = all && typed.count(topic) && raw.count(topic) && typed.at(topic) > 0 && raw.at(topic) > 0;
    if (all) return true;
    peer.Wait(500ms);  // returns early only if it exits
  }
  return false;
}

void ExpectPipelineAlive(ServiceTest& t, const std::string& when) {
  for (const char* s : kPipeline) {
    Process* p = t.Find(s);
    ASSERT_NE(p, nullptr) << s;
    EXPECT_TRUE(p->Running()) << s << " died " << when << ":\n" << p->Log();
    EXPECT_TRUE(t.health().IsHealthy(s)) << s << " not healthy " << when;
  }
}

// Disabled in the default run: the teach request got no reply within 20 s in 3
// of 7 runs (session 7). The lost replies were the command readers' keep-last
// 10 (fixed in session 8). Run again on 2026-12-15 (session 9), 2 of 2 failed
// differently: "refused: busy: a run is in progress" — the peer's random but
// valid SupervisorRequests start runs of their own (without DDS-Security any
// participant may command the supervisor), so the test's teach is refused.
// The supervisor is right; the test must wait out or abort the peer's runs,
// or keep the peer off the supervisor's request topic (docs/reliability.md).
TEST(FuzzPeer, DISABLED_PositioningSurvivesRandomAndMalformedSamplesOnEveryTopic) {
  ServiceTest t;
  for (const char* s : {"stage", "imaging", "dfd", "servo"}) {
    std::vector<std::string> args;
    if (std::string(s) == "imaging") args = {"--scenario", "thesis-sem-1000x"};
    Process& p = t.Start(s, args);
    ASSERT_TRUE(t.WaitHealthy(s, 90s)) << p.Log();
  }
  Process& sup = t.Start("supervisor", {"--set", "report_dir=" + t.log_dir(), "--set", "max_iterations=120"});
  ASSERT_TRUE(t.WaitHealthy("supervisor", 90s)) << sup.Log();
  StageWatch stage(t);
  // Matched with the real supervisor before the peer comes: the peer also
  // reads the request topic, and a client that took it for the server would
  // write its request before the supervisor's reader matched (lost, volatile).
  SupClient c(t.participant(), dds::topics::kSupervisorRequest);
  ASSERT_TRUE(c.WaitForServer(20s));

  Process& peer = t.StartExecutable("fuzz", BinDir() + "/semvs_fuzz_peer", {"--seed", "19", "--rate-hz", "10"});
  ASSERT_TRUE(WaitCoverage(peer, 60s)) << peer.Log();
  ExpectPipelineAlive(t, "under the first fuzz samples");

  msg::SupervisorRequest teach;
  teach.kind(msg::SUP_TEACH);
  auto taught = RunToEnd(c, teach, 300s);
  ASSERT_TRUE(taught.ok()) << taught.status().ToString() << "\n" << sup.Log();

  msg::SupervisorRequest req;
  req.kind(msg::SUP_POSITION);
  req.move_to_start(true);
  req.start_offset(dds::ToMsg(Pose6{3, -2, 20, 0, 0, 1.0 * kDegToRad}));
  auto pos = RunToEnd(c, req, 600s);
  if (pos.ok() && pos->converged()) {
    const Pose6 e = dds::FromMsg(pos->final_error());
    EXPECT_LT(std::abs(e.x_um), 0.2);
    EXPECT_LT(std::abs(e.y_um), 0.2);
    EXPECT_LT(std::abs(e.z_um), 5.0);
    EXPECT_LT(std::abs(e.rz_rad), 0.01 * kDegToRad);
    std::printf("converged: %s\n", pos->status().message().c_str());
  } else {
    // A safe stop: a named refusal, and the stage at rest.
    const std::string why = pos.ok() ? pos->status().message() : pos.status().ToString();
    std::printf("not converged: %s\n", why.c_str());
    EXPECT_FALSE(why.empty());
    EXPECT_TRUE(stage.WaitSettled(30s)) << "stage not at rest after: " << why;
  }
  ExpectPipelineAlive(t, "after the run");
  stage.Drain();
  EXPECT_GT(stage.seen, 0u);
  EXPECT_LE(stage.worst, 1.0) << "the stage left its travel";
  EXPECT_GT(stage.binding.ignored(), 0u) << "the peer's stage states never reached the test";

  ASSERT_EQ(peer.Stop(30s), 0) << peer.Log();  // a clean exit, not killed
  const std::string log = peer.Log();
  ASSERT_NE(log.find("fuzz: done"), std::string::npos) << log;
  const auto typed = PeerCounts(log, "fuzz-topic", "typed"), raw = PeerCounts(log, "fuzz-topic", "raw");
  for (const auto& topic : AllTopics()) {
    EXPECT_GT(typed.count(topic) ? typed.at(topic) : 0, 0u) << topic;
    EXPECT_GT(raw.count(topic) ? raw.at(topic) : 0, 0u) << topic;
  }
  // Hostile requests to the running services: refused, never accepted.
  const auto refused = PeerCounts(log, "fuzz-replies", "refused"), ok = PeerCounts(log, "fuzz-replies", "ok"),
             accepted = PeerCounts(log, "fuzz-replies", "accepted"), error = PeerCounts(log, "fuzz-replies", "error");
  namespace tp = dds::topics;
  for (const char* base : {tp::kImagingGrab, tp::kImagingCommand, tp::kStageCommand, tp::kDfdRequest,
                           tp::kServoRequest, tp::kSupervisorRequest}) {
    const std::string topic = dds::RequestTopic(base);
    EXPECT_GT(refused.count(topic) ? refused.at(topic) : 0, 0u) << topic;
    EXPECT_EQ(ok.count(topic) ? ok.at(topic) : 1, 0u) << topic;
    EXPECT_EQ(accepted.count(topic) ? accepted.at(topic) : 1, 0u) << topic;
    std::printf("%s: refused %llu, error %llu\n", topic.c_str(),
                static_cast<unsigned long long>(refused.count(topic) ? refused.at(topic) : 0),
                static_cast<unsigned long long>(error.count(topic) ? error.at(topic) : 0));
  }
  // After the flood, `semvs status` (its own process) sees every service up.
  const nlohmann::json st = StatusJson(t);
  ASSERT_TRUE(st.is_object()) << "semvs status --json gave no JSON";
  for (const char* s : kPipeline) {
    bool up = false;
    for (const auto& row : st["services"])
      if (row["name"] == s)  // degraded: a refused input sample named, still serving (the servo's hand-eye)
        up = row["alive"].get<bool>() && (row["health"] == "ok" || row["health"] == "degraded");
    EXPECT_TRUE(up) << s << ": " << st.dump();
  }
}

}  // namespace
}  // namespace semvs::testing
