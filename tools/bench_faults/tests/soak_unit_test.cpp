// The soak's /proc reading and growth fit, the reply's halt parsing, the
// partition rig's QoS file (no processes, no network).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "faults.h"
#include "netns_link.h"
#include "soak.h"

namespace semvs::bench_faults {
namespace {

TEST(SoakStats, SlopeOfALineIsItsGrowthPerRun) {
  EXPECT_DOUBLE_EQ(SlopePerIndex({100, 104, 108, 112}), 4.0);
  EXPECT_DOUBLE_EQ(SlopePerIndex({5, 5, 5}), 0.0);
  EXPECT_DOUBLE_EQ(SlopePerIndex({7}), 0.0);
  // A one-off jump in the middle counts for less than steady growth.
  EXPECT_LT(SlopePerIndex({100, 100, 200, 200}), 50.0);
}

TEST(SoakStats, ReadsThisProcessAndSeesANewThreadAndFd) {
  const ProcStats before = ReadProcStats(static_cast<int>(getpid()));
  ASSERT_TRUE(before.ok);
  EXPECT_GT(before.rss_kb, 0);
  EXPECT_GE(before.threads, 1);
  std::ifstream extra("/proc/self/status");
  bool stop = false;
  std::thread t([&] {
    while (!stop) std::this_thread::yield();
  });
  const ProcStats during = ReadProcStats(static_cast<int>(getpid()));
  stop = true;
  t.join();
  EXPECT_EQ(during.threads, before.threads + 1);
  EXPECT_EQ(during.fds, before.fds + 1);
  EXPECT_FALSE(ReadProcStats(-5).ok);
}

TEST(FaultReply, HaltTimeIsReadFromTheSupervisorsWords) {
  auto h = HaltFromReply("fault: required service 'servo' disappeared; stage stopped in 12.5 ms (its state after the stop)");
  ASSERT_TRUE(h);
  EXPECT_DOUBLE_EQ(*h, 0.0125);
  EXPECT_FALSE(HaltFromReply("fault: x; stage stop sent, but no stage state after it within 2 s (stage lost?)"));
  EXPECT_FALSE(HaltFromReply("stage stopped in soon"));
  EXPECT_FALSE(HaltFromReply("stage stopped in -3 ms"));
}

TEST(FaultPlan, FaultNamesRoundTripAndUnknownIsRefused) {
  for (Fault f : {Fault::kKill, Fault::kHang, Fault::kPartition}) EXPECT_EQ(*ParseFault(ToString(f)), f);
  EXPECT_FALSE(ParseFault("unplug").ok());
  FaultRowOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.hang_s = 1e300;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("hang_s"), std::string::npos);
}

TEST(NetnsQos, TheBenchProfileIsAddedBesideTheRepoProfiles) {
  const std::string dir = ::testing::TempDir();
  const std::string repo = dir + "/repo_qos.xml", out = dir + "/bench_qos.xml";
  std::ofstream(repo) << "<dds><profiles>\n    <transport_descriptors>\n    </transport_descriptors>\n"
                         "    <participant profile_name=\"semvs_loopback\"/>\n  </profiles></dds>\n";
  std::string why;
  ASSERT_TRUE(WriteNetnsQosFile(repo, out, "10.253.9.1", "10.253.9.2", &why)) << why;
  std::stringstream ss;
  ss << std::ifstream(out).rdbuf();
  const std::string xml = ss.str();
  EXPECT_NE(xml.find("profile_name=\"semvs_bench_near\""), std::string::npos);
  EXPECT_NE(xml.find("profile_name=\"semvs_bench_far\""), std::string::npos);
  EXPECT_NE(xml.find("<interfaceWhiteList><address>10.253.9.1</address>"), std::string::npos);
  EXPECT_NE(xml.find("profile_name=\"semvs_loopback\""), std::string::npos);
  EXPECT_NE(xml.find("<address>10.253.9.2</address>"), std::string::npos);
  EXPECT_LT(xml.find("semvs_udp_bench_far"), xml.find("</transport_descriptors>"));
  std::ofstream(repo) << "<dds/>";
  EXPECT_FALSE(WriteNetnsQosFile(repo, out, "a", "b", &why));
}

}  // namespace
}  // namespace semvs::bench_faults
