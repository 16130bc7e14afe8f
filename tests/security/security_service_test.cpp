// DDS-Security at service level: a secured semvs-stage with the CLI, and
// what a participant without credentials (Fast DDS, or Cyclone DDS as a
// second vendor) and an identity without permission can do to it: nothing.
// Real processes on a private domain; every wait is on a condition with a
// timeout; the negative checks observe a window in which a secured peer
// provably receives (positive control in the same window).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/security/pki.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {
namespace fs = std::filesystem;

// A security directory for this test (stage, cli, tracker identities); the
// test process itself then runs as `cli` (the harness's participant reads
// $SEMVS_SECURITY), and the services it starts inherit the directory.
struct SecuredWorld {
  std::string dir;
  explicit SecuredWorld(bool secure_this_process = true) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir = (fs::temp_directory_path() / ("semvs-sec-" + std::string(info->name()) + "-" + std::to_string(getpid())))
              .string();
    fs::remove_all(dir);
    security::InitOptions o;
    o.dir = dir;
    o.identities = {"stage", "cli", "tracker"};
    security::Init(o);
    if (secure_this_process) {
      ::setenv("SEMVS_SECURITY", dir.c_str(), 1);
      ::setenv("SEMVS_IDENTITY", "cli", 1);
    }
  }
  ~SecuredWorld() {
    ::unsetenv("SEMVS_SECURITY");
    ::unsetenv("SEMVS_IDENTITY");
    fs::remove_all(dir);
  }
};

msg::StageCommand RelativeX(double x_um) {
  msg::StageCommand c;
  c.kind(msg::STAGE_MOVE_RELATIVE);
  Pose6 p;
  p.x_um = x_um;
  c.target(dds::ToMsg(p));
  return c;
}

// Latest stage state after `n` fresh samples (nullopt if they do not come).
std::optional<msg::StageState> FreshState(dds::Reader<msg::StageState>& r, int n, std::chrono::milliseconds timeout) {
  msg::StageState s;
  const auto deadline = dds::Clock::now() + timeout;
  for (int i = 0; i < n; ++i) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
    if (left.count() <= 0 || !r.WaitTake(&s, left)) return std::nullopt;
  }
  return s;
}

// Runs `semvs ARGS...` on the test's domain; returns {exit code, output}.
std::pair<int, std::string> RunCli(ServiceTest& t, const std::string& name, const std::vector<std::string>& args) {
  Process& p = t.StartExecutable(name, BinDir() + "/semvs", args);
  const int code = p.Wait(60s);
  return {code, p.Log()};
}

std::map<std::string, std::string> CycloneLoopbackEnv(uint32_t domain) {
  return {{"SEMVS_DOMAIN", std::to_string(domain)},
          {"CYCLONEDDS_URI",
           "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
           "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto"
           "</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>"}};
}

// The Cyclone DDS peer's JSON line: states read, matches, moves sent.
std::map<std::string, double> RunCyclonePeer(ServiceTest& t, double listen_s, double move_x_um) {
  const std::string log = t.log_dir() + "/cyclone_peer.log";
  Process p("cyclone_peer", SEMVS_CYCLONE_PEER,
            {std::to_string(t.domain()), std::to_string(listen_s), std::to_string(move_x_um)},
            CycloneLoopbackEnv(t.domain()), log);
  EXPECT_EQ(p.Wait(std::chrono::milliseconds(static_cast<int64_t>(listen_s * 1000) + 20000)), 0) << p.Log();
  std::map<std::string, double> out;
  const std::regex kv("\"([a-z_]+)\":(-?[0-9.]+)");
  const std::string text = p.Log();
  for (auto it = std::sregex_iterator(text.begin(), text.end(), kv); it != std::sregex_iterator(); ++it)
    out[(*it)[1]] = std::stod((*it)[2]);
  EXPECT_TRUE(out.count("states")) << text;
  return out;
}

TEST(Security, SecuredStageWithTheCliReadsStateAndMoves) {
  SecuredWorld w;
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  EXPECT_NE(stage.Log().find("secured as 'stage'"), std::string::npos) << stage.Log();
  auto [code, out] = RunCli(t, "cli_state", {"stage", "state", "--json"});
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("\"x_um\""), std::string::npos) << out;
  std::tie(code, out) = RunCli(t, "cli_move", {"stage", "move", "--rel", "7,0,0,0,0,0", "--wait"});
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("settled at"), std::string::npos) << out;
  auto states = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  const auto s = FreshState(*states, 3, 10s);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->pose().x_um(), 7.0, 0.05);
}

TEST(Security, FastDdsWithoutCredentialsSeesNothingAndMovesNothing) {
  SecuredWorld w;
  ServiceTest t;  // secured, as cli: the positive control
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  auto secured_states = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  const auto before = FreshState(*secured_states, 1, 10s);
  ASSERT_TRUE(before.has_value());

  dds::ParticipantOptions o;
  o.domain_id = t.domain();
  o.security_dir = "";  // a plain Fast DDS participant on the same domain
  o.name = "intruder";
  dds::Participant intruder(o);
  auto states = intruder.MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  auto commands = intruder.MakeWriter<msg::StageCommand>(dds::RequestTopic(dds::topics::kStageCommand),
                                                         dds::qos::kCommand);
  // The window: while the secured reader takes 200 fresh states (~2 s at
  // 100 Hz), the intruder listens and keeps sending moves.
  int intruder_states = 0, sent = 0;
  msg::StageState s;
  for (int i = 0; i < 200; ++i) {
    ASSERT_TRUE(secured_states->WaitTake(&s, 5s)) << "the secured control stopped receiving";
    dds::SampleInfo info;
    while (states->TakeNext(&s, &info))
      if (info.valid_data) ++intruder_states;
    if (i % 20 == 0) {
      msg::StageCommand c = RelativeX(12.5);
      c.id().request_id(static_cast<uint64_t>(1000 + i));
      c.id().requester(intruder.guid_prefix());
      sent += commands->Write(c) ? 1 : 0;
    }
  }
  EXPECT_GT(sent, 0);
  EXPECT_EQ(intruder_states, 0);
  EXPECT_EQ(states->matched(), 0);
  EXPECT_EQ(commands->matched(), 0);
  const auto after = FreshState(*secured_states, 1, 5s);
  ASSERT_TRUE(after.has_value());
  EXPECT_NEAR(after->pose().x_um(), before->pose().x_um(), 1e-6) << "the stage moved for an unauthenticated peer";
  EXPECT_EQ(after->last_command_id(), before->last_command_id());
}

TEST(Security, CyclonePeerMovesAnUnsecuredStage) {  // control of the next test: the peer works
  if (std::string(SEMVS_CYCLONE_PEER).empty()) GTEST_SKIP() << "cyclonedds-dev not installed";
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  auto peer = RunCyclonePeer(t, 3.0, 12.5);
  EXPECT_GT(peer["states"], 0) << "the Cyclone peer read no stage state";
  auto states = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  const auto s = FreshState(*states, 1, 5s);
  ASSERT_TRUE(s.has_value());
  EXPECT_GT(s->pose().x_um(), 1.0) << "the Cyclone peer's moves did not reach an unsecured stage";
}

TEST(Security, CyclonePeerWithoutCredentialsSeesNothingAndMovesNothing) {
  if (std::string(SEMVS_CYCLONE_PEER).empty()) GTEST_SKIP() << "cyclonedds-dev not installed";
  SecuredWorld w;
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  auto states = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  const auto before = FreshState(*states, 1, 10s);
  ASSERT_TRUE(before.has_value());
  auto peer = RunCyclonePeer(t, 3.0, 12.5);
  EXPECT_GT(peer["moves_sent"], 0);
  EXPECT_EQ(peer["states"], 0);
  EXPECT_EQ(peer["state_writers_matched"], 0);
  EXPECT_EQ(peer["command_readers_matched"], 0);
  const auto after = FreshState(*states, 1, 5s);  // the secured stage kept publishing meanwhile
  ASSERT_TRUE(after.has_value());
  EXPECT_NEAR(after->pose().x_um(), before->pose().x_um(), 1e-6);
  EXPECT_EQ(after->last_command_id(), before->last_command_id());
}

TEST(Security, IdentityWithoutPermissionIsRefusedAtWriterCreation) {
  SecuredWorld w;
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  dds::ParticipantOptions o;
  o.domain_id = t.domain();
  o.identity = "tracker";  // authenticated, but its role may not command the stage
  dds::Participant tracker(o);
  try {
    tracker.MakeWriter<msg::StageCommand>(dds::RequestTopic(dds::topics::kStageCommand), dds::qos::kCommand);
    ADD_FAILURE() << "the tracker identity created a stage command writer";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("refused: identity 'tracker' may not publish 'rt/semvs/stage/command_request'"),
              std::string::npos)
        << e.what();
  }
  // What it may do still works: its own state topic.
  EXPECT_NO_THROW(tracker.MakeWriter<msg::TrackerState>(dds::topics::kTrackerState, dds::qos::kImageReliable));
  // The CLI run as that identity is refused the same way, and nothing moved.
  auto [code, out] = RunCli(t, "cli_move", {"--identity", "tracker", "stage", "move", "--rel", "5,0,0,0,0,0"});
  EXPECT_NE(code, 0) << out;
  EXPECT_NE(out.find("refused: identity 'tracker'"), std::string::npos) << out;
  auto states = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  const auto s = FreshState(*states, 2, 5s);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->pose().x_um(), 0.0, 1e-6);
}

// Starts semvs-stage on `dir` and expects it to refuse to start, saying `expect`.
void ExpectStageRefuses(ServiceTest& t, const std::string& dir, const std::string& expect) {
  Process& stage = t.Start("stage", {"--security", dir});
  const int code = stage.Wait(30s);
  EXPECT_EQ(code, 3) << stage.Log();
  EXPECT_NE(stage.Log().find(expect), std::string::npos) << stage.Log();
}

TEST(Security, TamperedPermissionsStopTheStageAtStart) {
  SecuredWorld w(false);
  ServiceTest t;
  const std::string p7s = w.dir + "/identities/stage/permissions.p7s";
  std::stringstream ss;
  ss << std::ifstream(p7s).rdbuf();
  std::string text = ss.str();
  const size_t at = text.find("<default>DENY</default>");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 23, "<default>ALLOW</default>");
  std::ofstream(p7s, std::ios::trunc) << text;
  ExpectStageRefuses(t, w.dir, "permissions " + fs::absolute(p7s).string() + ": signature does not verify");
}

TEST(Security, ExpiredOrForeignCertificateStopsTheStageAtStart) {
  SecuredWorld w(false);
  ServiceTest t;
  security::IssueOptions past;
  past.not_before_days = -30;
  past.days = 1;
  security::AddIdentity(w.dir, "stage", "stage", past, /*renew=*/true);
  const std::string cert = fs::absolute(w.dir + "/identities/stage/cert.pem").string();
  ExpectStageRefuses(t, w.dir, "certificate " + cert + " expired on");

  const std::string other = w.dir + "-other";
  security::InitOptions o;
  o.dir = other;
  o.identities = {"stage"};
  security::Init(o);
  fs::copy_file(other + "/identities/stage/cert.pem", cert, fs::copy_options::overwrite_existing);
  fs::copy_file(other + "/identities/stage/key.pem", w.dir + "/identities/stage/key.pem",
                fs::copy_options::overwrite_existing);
  fs::remove_all(other);
  ExpectStageRefuses(t, w.dir, "certificate " + cert + " was not issued by the identity CA");
}

}  // namespace
}  // namespace semvs::testing
