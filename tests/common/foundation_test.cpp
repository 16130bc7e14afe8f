// Foundation service-level tests: real processes, real DDS, private domains.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "semvs/dds/request_reply.h"
#include "semvs/dds/writer_binding.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

std::string Peer() { return BinDir() + "/semvs_test_peer"; }

void ExchangeFrames(const std::string& profile, int bad) {
  ServiceTest t(profile);
  const std::vector<std::string> common{"--width", "1024", "--height", "768", "--count", "3", "--profile", profile};
  auto sub_args = common;
  sub_args.insert(sub_args.begin(), "sub");
  sub_args.insert(sub_args.end(), {"--expect-rejected", std::to_string(bad)});
  auto pub_args = common;
  pub_args.insert(pub_args.begin(), "pub");
  pub_args.insert(pub_args.end(), {"--bad", std::to_string(bad)});
  Process& sub = t.StartExecutable("sub", Peer(), sub_args);
  Process& pub = t.StartExecutable("pub", Peer(), pub_args);
  EXPECT_EQ(pub.Wait(60s), 0) << pub.Log();
  EXPECT_EQ(sub.Wait(60s), 0) << sub.Log();
}

TEST(FrameExchange, Shm1024x768EveryByteAndHeader) { ExchangeFrames("semvs_shm_only", 0); }
TEST(FrameExchange, UdpLoopback1024x768EveryByteAndHeader) { ExchangeFrames("semvs_udp_only", 0); }
// One bad + three good frames fit the image_reliable history (keep last 4), so none is overwritten.
TEST(FrameExchange, BufferDisagreeingWithHeaderIsRejectedNotFatal) { ExchangeFrames("semvs_loopback", 1); }

using EchoClient = dds::Client<msg::ColumnCommand, msg::ColumnReply>;

TEST(RequestReply, AbsentServerTimesOutWithClearError) {
  ServiceTest t;
  EchoClient client(t.participant(), "rt/semvs/test/echo");
  msg::ColumnCommand req;
  req.value(1);
  const auto start = dds::Clock::now();
  auto r = client.Call(req, 300ms);
  const auto took = dds::Clock::now() - start;
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kTimeout);
  EXPECT_NE(r.status().message().find("rt/semvs/test/echo_request"), std::string::npos) << r.status().message();
  EXPECT_GE(took, 300ms);
}

// Replies nobody waits for are kept for at most kMaxPendingRequests requests,
// the oldest dropped first (the soak's supervisor grew ~86 KB per run here).
TEST(RequestReply, UnclaimedRepliesAreCappedOldestFirst) {
  ServiceTest t;
  Process& echo = t.Start("echo");
  ASSERT_TRUE(t.WaitHealthy("echo")) << echo.Log();
  EchoClient client(t.participant(), "rt/semvs/test/echo");
  msg::ColumnCommand req;
  req.value(1);
  std::vector<uint64_t> unclaimed;
  const size_t n = EchoClient::kMaxPendingRequests + 36;
  for (size_t i = 0; i < n; ++i) {
    const uint64_t id = client.Send(&req, 10s);
    ASSERT_NE(id, 0u);
    unclaimed.push_back(id);
    // A claimed call after it: its wait takes the unclaimed reply off the wire too.
    auto r = client.Call(req, 10s);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
  }
  // The cap counts the claimed call's own queue too while it drains.
  const size_t kept = client.pending_requests();
  EXPECT_LE(kept, EchoClient::kMaxPendingRequests);
  EXPECT_GE(kept, EchoClient::kMaxPendingRequests - 1);
  auto newest = client.WaitReply(unclaimed.back(), 1s);
  EXPECT_TRUE(newest.ok()) << newest.status().ToString();
  auto oldest = client.WaitReply(unclaimed.front(), 200ms);
  EXPECT_EQ(oldest.status().code(), StatusCode::kTimeout);
  EXPECT_EQ(client.pending_requests(), kept - 1);
}

// A reply is trusted by its writer, not by the request id it echoes: a
// forger that copies a request's id (it sees every request) is ignored and
// counted once the client trusts only the server's process (issue 19).
TEST(RequestReply, RepliesFromAWriterOtherThanTheTrustedServerAreIgnored) {
  ServiceTest t;
  Process& echo = t.Start("echo");
  ASSERT_TRUE(t.WaitHealthy("echo")) << echo.Log();
  dds::ParticipantOptions po;
  po.domain_id = t.domain();
  po.name = "semvs-forger";
  dds::Participant forger_participant(po);
  auto forger = forger_participant.MakeWriter<msg::ColumnReply>(dds::ReplyTopic("rt/semvs/test/echo"), dds::qos::kReply);
  EchoClient client(t.participant(), "rt/semvs/test/echo");
  dds::WriterBinding echo_replies(t.health(), "echo", "echo replies");
  client.TrustRepliesFrom([&](const dds::SampleInfo& info) { return echo_replies.Accept(info); });
  ASSERT_TRUE(forger->WaitForMatch(1, 10s));
  msg::ColumnCommand req;
  req.value(4);
  const uint64_t id = client.Send(&req, 10s);
  ASSERT_NE(id, 0u);
  msg::ColumnReply fake;
  dds::SetReplyStatus(&fake, msg::RequestId(), msg::REPLY_OK, "forged");
  fake.status().id().requester(client.requester());
  fake.status().id().request_id(id);
  fake.state().magnification(666);
  ASSERT_TRUE(forger->Write(fake));
  auto r = client.WaitReply(id, 10s);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_DOUBLE_EQ(r->state().magnification(), 8) << r->status().message();
  // The forgery is not queued behind the real reply either: it was dropped.
  ASSERT_TRUE(forger->WaitForAcknowledgments(10s));
  auto again = client.WaitReply(id, 300ms);
  EXPECT_EQ(again.status().code(), StatusCode::kTimeout) << (again.ok() ? again->status().message() : "");
  EXPECT_EQ(client.forged_replies(), 1u);
  EXPECT_GE(echo_replies.ignored(), 1u);
}

TEST(RequestReply, ServerRefusesOrErrorsWithExplicitReply) {
  ServiceTest t;
  Process& echo = t.Start("echo");
  ASSERT_TRUE(t.WaitHealthy("echo")) << echo.Log();
  EchoClient client(t.participant(), "rt/semvs/test/echo");
  msg::ColumnCommand req;
  req.value(21);
  auto ok = client.Call(req, 10s);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->status().code(), msg::REPLY_OK);
  EXPECT_DOUBLE_EQ(ok->state().magnification(), 42);
  EXPECT_EQ(ok->status().id().requester(), client.requester());

  req.value(-1);
  auto refused = client.Call(req, 10s);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kRefused);
  EXPECT_NE(refused.status().message().find("value must be >= 0"), std::string::npos);

  req.value(std::nan(""));
  auto failed = client.Call(req, 10s);
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.status().code(), StatusCode::kFailed);
  // WaitReplyAny keeps the reply itself (code, message, body).
  req.value(-1);
  const uint64_t id = client.Send(&req, 10s);
  ASSERT_NE(id, 0u);
  auto raw = client.WaitReplyAny(id, 10s);
  ASSERT_TRUE(raw.ok()) << raw.status().ToString();
  EXPECT_EQ(raw->status().code(), msg::REPLY_REFUSED);
  EXPECT_NE(raw->status().message().find("value must be >= 0"), std::string::npos);
  EXPECT_EQ(echo.Stop(), 0) << echo.Log();
}

TEST(ManagedService, CleanStopOnSigtermAndDeathSeenByMonitor) {
  ServiceTest t;
  Process& a = t.Start("echo");
  ASSERT_TRUE(t.WaitHealthy("echo")) << a.Log();
  EXPECT_TRUE(t.health().IsHealthy("echo"));
  a.Kill();  // no goodbye: liveliness must tell
  EXPECT_TRUE(t.health().WaitGone("echo", 10s));
  Process& b = t.Start("echo");
  ASSERT_TRUE(t.WaitHealthy("echo")) << b.Log();
  EXPECT_EQ(b.Stop(), 0) << b.Log();
}

// A service that hangs longer than its health lease (SIGSTOP 5 s: the 1 s
// silent lease expires, the 10 s participant lease does not) is seen gone, and after SIGCONT it is seen
// healthy again by the same long-lived monitor within about one lease — no
// restart of anything. (Issue 19: the monitor never marked it alive again.)
TEST(ManagedService, HungServiceIsHealthyAgainAfterItResumes) {
  ServiceTest t;
  Process& a = t.Start("echo");
  ASSERT_TRUE(t.WaitHealthy("echo")) << a.Log();
  ASSERT_EQ(::kill(a.pid(), SIGSTOP), 0);
  const auto t0 = dds::Clock::now();
  EXPECT_TRUE(t.health().WaitGone("echo", 10s));
  const double gone_s = std::chrono::duration<double>(dds::Clock::now() - t0).count();
  // Hold it stopped 5 s, as the fault bench's hang does (within the 10 s
  // participant lease: no side drops the other, see semvs_qos.xml).
  while (dds::Clock::now() - t0 < 5s) t.health().WaitForChange(100ms);
  ASSERT_EQ(::kill(a.pid(), SIGCONT), 0);
  const auto t1 = dds::Clock::now();
  EXPECT_TRUE(t.WaitHealthy("echo")) << a.Log();
  const double back_s = std::chrono::duration<double>(dds::Clock::now() - t1).count();
  std::printf("[health] hung echo: gone after %.2f s, healthy again %.2f s after SIGCONT\n", gone_s, back_s);
  EXPECT_LT(gone_s, 1.5 + 0.5);
  EXPECT_LT(back_s, 1.5 + 0.5);
  EXPECT_EQ(a.Stop(), 0) << a.Log();
}

bool LockHeld(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return false;
  const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  ::close(fd);
  return held;
}

// Whether this process maps `path` (/proc/self/maps).
bool MappedHere(const std::string& path) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line))
    if (line.find(path) != std::string::npos) return true;
  return false;
}

std::set<std::string> FastDdsShmLocks() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("fastrtps_", 0) == 0 && n.size() > 3 && n.compare(n.size() - 3, 3, "_el") == 0) out.insert(n);
  }
  return out;
}

// kill -9 leaves a service's SHM segments behind; the next service to start
// removes them (the owner's lock is free), and nothing of a live process.
TEST(ManagedService, StaleShmOfAKilledServiceIsRemovedAtTheNextStart) {
  // Shared memory only: the default profile is UDP (semvs_qos.xml).
  ServiceTest t("semvs_shm_only");
  const auto before = FastDdsShmLocks();
  Process& a = t.Start("echo", {"--profile", "semvs_shm_only"});
  ASSERT_TRUE(t.WaitHealthy("echo")) << a.Log();
  std::set<std::string> its;
  for (const auto& n : FastDdsShmLocks())
    if (!before.count(n)) its.insert(n);
  if (its.empty()) GTEST_SKIP() << "the echo service made no SHM segment here (SHM transport off?)";
  a.Kill();
  ASSERT_TRUE(t.health().WaitGone("echo", 10s));
  // Other tests may run beside this one (ctest -j): a new name whose lock is
  // still held after the kill is a live neighbour's, not the killed echo's.
  for (auto it = its.begin(); it != its.end();) it = LockHeld("/dev/shm/" + *it) ? its.erase(it) : std::next(it);
  ASSERT_FALSE(its.empty()) << "the killed echo left no unlocked SHM file to clean";
  // The cleaner leaves files younger than 1 s alone (a segment being made).
  for (const auto& n : its) {
    const auto p = std::filesystem::path("/dev/shm") / n;
    std::error_code ec;
    while (std::filesystem::exists(p, ec) &&
           std::filesystem::file_time_type::clock::now() - std::filesystem::last_write_time(p, ec) < 1200ms)
      t.health().WaitForChange(50ms);
  }
  Process& b = t.Start("echo", {"--profile", "semvs_shm_only"});
  ASSERT_TRUE(t.WaitHealthy("echo")) << b.Log();
  const auto now = FastDdsShmLocks();
  for (const auto& n : its) {
    if (!now.count(n)) continue;
    // A segment's name is random, so it must be gone. A port
    // (fastrtps_port<N>) may be taken again by the new service at the same
    // number, or kept because a live peer still maps it — this test's own
    // participant sent to the killed echo (shm_clean.h).
    EXPECT_EQ(n.rfind("fastrtps_port", 0), 0u) << n << " of the killed service is still there";
    const std::string port = n.substr(0, n.size() - 3);
    EXPECT_TRUE(LockHeld("/dev/shm/" + n) || MappedHere("/dev/shm/" + port))
        << n << " is still there, nobody holds it and nobody maps its port";
  }
  EXPECT_EQ(b.Stop(), 0) << b.Log();
}

TEST(ManagedService, BadOptionsExitWithUsageCode) {
  ServiceTest t;
  Process& p = t.Start("echo", {"--profile", "no_such_profile"});
  EXPECT_EQ(p.Wait(20s), 2) << p.Log();
  Process& q = t.Start("echo", {"--set", "novalue"});
  EXPECT_EQ(q.Wait(20s), 2) << q.Log();
  Process& r = t.Start("echo", {"--log-level", "bogus"});  // ran with no log at all before
  EXPECT_EQ(r.Wait(20s), 2) << r.Log();
  EXPECT_NE(r.Log().find("bogus"), std::string::npos) << r.Log();
}

}  // namespace
}  // namespace semvs::testing
