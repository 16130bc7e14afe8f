// One fault of each kind mid-run, on the pipeline as processes (stage,
// imaging on the simulator, dfd, servo, supervisor), through the same code as
// `semvs bench faults`: the lost service is named within its health lease
// (bound here at 3x the 1.5 s target for a loaded CI machine), the stage is
// at rest soon after (a state published after the stop), and the service
// comes back — restarted, resumed or healed — without restarting anything
// else, and a new run converges. Each test runs in a private network
// namespace (tools/netns-run.sh); the partition one makes its own veth link.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "faults.h"
#include "netns_link.h"
#include "rig.h"
#include "semvs/dds/participant.h"

namespace semvs::bench_faults {
namespace {

using namespace std::chrono_literals;

constexpr double kDetectBoundS = 4.5;  // the 1.5 s target, 3x for CI
constexpr double kHaltBoundS = 0.75;   // the 0.25 s target, 3x for CI

// The partition rig's QoS profile must be known before this process's first
// participant: the library is loaded once per process.
class NetnsQosEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    const std::string dir = std::string(SEMVS_TEST_LOG_DIR) + "/FaultRows-qos-" + std::to_string(getpid());
    std::filesystem::create_directories(dir);
    NetnsLink addresses("probe", dir);
    const std::string path = dir + "/semvs_qos_bench.xml";
    std::string why;
    ASSERT_TRUE(WriteNetnsQosFile(dds::QosFilePath(), path, addresses.near_ip(), addresses.far_ip(), &why)) << why;
    setenv("SEMVS_QOS_FILE", path.c_str(), 1);
  }
};
[[maybe_unused]] const auto* const kQosEnv = ::testing::AddGlobalTestEnvironment(new NetnsQosEnvironment);

std::string LogDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(SEMVS_TEST_LOG_DIR) + "/" + info->test_suite_name() + "." + info->name();
}

RigOptions Options() {
  RigOptions o;
  o.run_dir = LogDir();
  o.bin_dir = SEMVS_TEST_BIN_DIR;
  o.start_timeout_s = 120;
  // Copying frames: under load the zero-copy path overwrites a frame the dfd
  // is still reading during the teach's sweep, and the dfd then reports an
  // error the supervisor takes for a loss (docs/reliability.md, "Found").
  o.frame_transport = "copy";
  return o;
}

void StartAndTeach(Rig& rig) {
  Status s = rig.Start();
  ASSERT_TRUE(s.ok()) << s.ToString();
  s = rig.Teach(300s);
  ASSERT_TRUE(s.ok()) << s.ToString();
}

void ExpectNamedHaltedRecovered(const FaultRow& row) {
  std::printf("fault row: %s\n", row.Json().dump().c_str());
  ASSERT_TRUE(row.measured) << row.why_not;
  EXPECT_TRUE(row.named) << row.message;
  ASSERT_TRUE(row.detected_s) << row.message;
  EXPECT_LE(*row.detected_s, kDetectBoundS) << row.message;
  if (row.stage_halted_s) {
    EXPECT_LE(*row.stage_halted_s, kHaltBoundS) << row.message;
  }
  EXPECT_FALSE(row.others_restarted);
  EXPECT_TRUE(row.recovered) << row.recovery;
}

// Disabled until 2026-12-15 (4 of 5: "no dfd estimate" after every re-grab):
// a restarted service's peers could not reach it when the SHM cleaner had
// removed the port they still mapped (docs/reliability.md), fixed then.
TEST(FaultRows, KilledDfdMidRunIsNamedTheStageHaltsAndARestartRecovers) {
  Rig rig(Options());
  StartAndTeach(rig);
  if (HasFatalFailure()) return;
  const FaultRow row = RunFaultRow(rig, "dfd", Fault::kKill, false, FaultRowOptions{}, nullptr);
  ExpectNamedHaltedRecovered(row);
  // The halt is the supervisor's own reading of a state after its stop.
  ASSERT_TRUE(row.stage_halted_s) << row.message;
}

TEST(FaultRows, HungServoMidContinuousRunIsNamedAndResumesWithoutRestart) {
  Rig rig(Options());
  StartAndTeach(rig);
  if (HasFatalFailure()) return;
  const int pid = rig.Find("servo")->pid();
  const FaultRow row = RunFaultRow(rig, "servo", Fault::kHang, true, FaultRowOptions{}, nullptr);
  ExpectNamedHaltedRecovered(row);
  ASSERT_TRUE(row.stage_halted_s) << row.message;
  EXPECT_EQ(rig.Find("servo")->pid(), pid) << "the hung servo was resumed, not replaced";
}

TEST(FaultRows, PartitionedImagingIsNamedAndHealsWithoutRestart) {
  NetnsLink link("imaging", LogDir());
  std::filesystem::create_directories(LogDir());
  std::string why;
  if (!link.Make(&why)) GTEST_SKIP() << "no partition rig on this machine: " << why;
  RigOptions o = Options();
  o.profile = kNetnsNearProfile;
  o.far_profile = kNetnsFarProfile;
  o.frame_transport = "copy";
  o.far_service = "imaging";
  o.link = &link;
  Rig rig(o);
  StartAndTeach(rig);
  if (HasFatalFailure()) return;
  const int pid = rig.Find("imaging")->pid();
  const FaultRow row = RunFaultRow(rig, "imaging", Fault::kPartition, false, FaultRowOptions{}, &link);
  ExpectNamedHaltedRecovered(row);
  EXPECT_EQ(rig.Find("imaging")->pid(), pid) << "the partitioned imaging was healed, not replaced";
}

// Disabled until session 8: the restarted supervisor was sometimes never seen
// healthy again by the rig's monitor (1 of 3 at load 13-16, once at load ~2)
// while losses came at the 3 s participant lease; with the silent lease
// (health.h) it passed 4 of 4 on 2026-12-15 (load 3-7), and once more under
// busy loops before it was enabled.
TEST(FaultRows, KilledSupervisorIsNamedByItsClientAndARestartRecovers) {
  Rig rig(Options());
  StartAndTeach(rig);
  if (HasFatalFailure()) return;
  const FaultRow row = RunFaultRow(rig, "supervisor", Fault::kKill, true, FaultRowOptions{}, nullptr);
  ExpectNamedHaltedRecovered(row);
  EXPECT_NE(row.message.find("supervisor service is gone"), std::string::npos) << row.message;
  // With its commander gone the stage stops its velocity itself.
  ASSERT_TRUE(row.stage_halted_s) << row.halted_from;
}

}  // namespace
}  // namespace semvs::bench_faults
