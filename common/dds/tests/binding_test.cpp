// HealthMonitor binding and WriterBinding (issue 19) with real participants
// in one process: who may speak for a service, two writers refused and named,
// rebinding when the bound writer is gone.
#include <gtest/gtest.h>
#include <unistd.h>

#include <memory>

#include "semvs/dds/health.h"
#include "semvs/dds/writer_binding.h"

namespace semvs::dds {
namespace {

using namespace std::chrono_literals;

uint32_t Domain() { return 200 + static_cast<uint32_t>(::getpid() % 30); }

std::unique_ptr<Participant> Make(const std::string& name) {
  ParticipantOptions o;
  o.domain_id = Domain();
  o.name = name;
  return std::make_unique<Participant>(o);
}

// Waits until `pred` holds, re-checking on every health event (or timeout).
template <typename Pred>
bool Until(HealthMonitor& m, Pred pred, std::chrono::seconds timeout = 20s) {
  const auto deadline = Clock::now() + timeout;
  while (!pred()) {
    if (Clock::now() >= deadline) return false;
    m.WaitForChange(200ms);
  }
  return true;
}

TEST(SameWriterProcess, FastDdsComparesTheProcessOtherVendorsTheWholePrefix) {
  EXPECT_TRUE(SameWriterProcess("010f7f010c32649a00000000", "010f7f010c32649a01000000"));
  EXPECT_FALSE(SameWriterProcess("010f7f010c32649a00000000", "010f7f010a329b3200000000"));
  EXPECT_FALSE(SameWriterProcess("0110aaaabbbbccccdddd0000", "0110aaaabbbbccccdddd0001"));
  EXPECT_TRUE(SameWriterProcess("0110aaaabbbbccccdddd0000", "0110aaaabbbbccccdddd0000"));
  EXPECT_FALSE(SameWriterProcess("", ""));
}

TEST(HealthBinding, OnlyTheNamedParticipantSpeaksNeverTwoAndTheBindingFollowsARestart) {
  auto observer = Make("semvs-observer");
  HealthMonitor monitor(*observer);
  WriterBinding binding(monitor, "foo", "foo samples");

  auto stray = Make("semvs-stray");
  HealthPublisher fake(*stray, "foo");
  fake.Publish(msg::LIFECYCLE_ACTIVE, msg::HEALTH_OK, "");
  ASSERT_TRUE(Until(monitor, [&] { return monitor.ignored_samples() > 0; }));
  EXPECT_FALSE(monitor.IsHealthy("foo"));
  EXPECT_FALSE(binding.AcceptWriter(stray->guid_prefix()));  // strict: nothing bound yet
  EXPECT_EQ(binding.ignored(), 1u);
  // (Participants of one process share the process part of their prefix: a
  // writer of another process is what a WriterBinding refuses.)
  const std::string elsewhere = "010f0000000000000000000a";

  auto first = Make("semvs-foo");
  auto health = std::make_unique<HealthPublisher>(*first, "foo");
  health->Publish(msg::LIFECYCLE_ACTIVE, msg::HEALTH_OK, "");
  ASSERT_TRUE(monitor.WaitHealthy("foo", 20s));
  EXPECT_EQ(monitor.BoundWriter("foo"), first->guid_prefix());
  EXPECT_TRUE(binding.AcceptWriter(first->guid_prefix()));
  EXPECT_FALSE(binding.AcceptWriter(elsewhere));

  // A stray "foo ERROR" changes nothing.
  const uint64_t before = monitor.ignored_samples();
  fake.Publish(msg::LIFECYCLE_ACTIVE, msg::HEALTH_ERROR, "stray");
  ASSERT_TRUE(Until(monitor, [&] { return monitor.ignored_samples() > before; }));
  EXPECT_TRUE(monitor.IsHealthy("foo"));

  // A second participant also named semvs-foo, while the first lives: refused and named.
  auto second = Make("semvs-foo");
  auto health2 = std::make_unique<HealthPublisher>(*second, "foo");
  health2->Publish(msg::LIFECYCLE_ACTIVE, msg::HEALTH_ERROR, "second");
  ASSERT_TRUE(Until(monitor, [&] {
    return monitor.Snapshot()["foo"].refused.find("two writers claim 'foo'") != std::string::npos;
  }));
  const auto snap = monitor.Snapshot()["foo"];
  EXPECT_NE(snap.refused.find("two writers claim 'foo'"), std::string::npos) << snap.refused;
  EXPECT_EQ(snap.writer, first->guid_prefix());
  EXPECT_TRUE(monitor.IsHealthy("foo"));

  // The first goes away: the waiting second binds (its ERROR is now the service's word).
  health.reset();
  first.reset();
  ASSERT_TRUE(Until(monitor, [&] { return monitor.BoundWriter("foo") == second->guid_prefix(); }));
  EXPECT_FALSE(monitor.IsHealthy("foo"));  // it said ERROR
  health2->Publish(msg::LIFECYCLE_ACTIVE, msg::HEALTH_OK, "");
  ASSERT_TRUE(monitor.WaitHealthy("foo", 20s));
  EXPECT_TRUE(binding.AcceptWriter(second->guid_prefix()));
}

}  // namespace
}  // namespace semvs::dds
