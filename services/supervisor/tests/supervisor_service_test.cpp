// Service-level tests of the supervisor: every service a separate process on
// a private domain, the simulator behind imaging.
#include "supervisor_test_util.h"

namespace semvs::testing {
namespace {

class SupervisorPipeline : public ::testing::Test {
 protected:
  ServiceTest t_;
};

TEST_F(SupervisorPipeline, RefusesToPositionWithoutTeachAndTeachesThenConverges) {
  StartPipeline(t_);
  if (HasFatalFailure()) return;
  SupClient c(t_.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_POSITION);
  auto refused = c.Call(req, 20s);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("no goal taught"), std::string::npos) << refused.status().message();

  req.kind(msg::SUP_TEACH);
  auto taught = RunToEnd(c, req, 180s);
  ASSERT_TRUE(taught.ok()) << taught.status().ToString();

  // A small offset: 3 µm, −2 µm, 20 µm out of focus, 1° about z.
  auto pos = RunToEnd(c, Position({3, -2, 20, 0, 0, 1.0 * kDegToRad}), 300s);
  ASSERT_TRUE(pos.ok()) << pos.status().ToString();
  EXPECT_TRUE(pos->converged()) << pos->status().message();
  ExpectWithin(dds::FromMsg(pos->final_error()), 0.2, 5.0, 0.01);
}

// Disabled from session 8 until the cause of "the restarted servo not seen
// healthy within 60 s" was found (2026-12-15: the SHM cleaner removed the
// killed servo's port, which its peers still mapped; docs/reliability.md).
// The restarted servo is not taught again: the supervisor sends it the
// taught desired image itself at the next run.
TEST_F(SupervisorPipeline, ServoKilledMidRunStopsTheStageAndNamesItThenRecovers) {
  StartPipeline(t_);
  if (HasFatalFailure()) return;
  SupClient c(t_.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  ASSERT_TRUE(RunToEnd(c, req, 180s).ok());
  auto status = t_.participant().MakeReader<msg::SupervisorStatus>(dds::topics::kSupervisorStatus, dds::qos::kCommand);
  ASSERT_TRUE(status->WaitForMatch(1, 20s));

  req.kind(msg::SUP_POSITION);
  req.move_to_start(true);
  req.start_offset(dds::ToMsg(Pose6{8, 3, 60, 0, 0, 3.0 * kDegToRad}));
  uint64_t id = 0;
  auto accepted = c.Call(req, 20s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  // Wait until the run is iterating, then kill the servo.
  msg::SupervisorStatus s;
  bool iterating = false;
  std::vector<msg::SupervisorStatus> iterations;
  while (!iterating && status->WaitTake(&s, 60s)) {
    if (s.iteration() >= 1) iterations.push_back(s);
    iterating = s.iteration() >= 3;
  }
  ASSERT_TRUE(iterating);
  // Each iteration's status (sent once its stage command has gone out) carries
  // the frame → command latency and each service's own compute for the frame.
  for (const auto& it : iterations) {
    EXPECT_GT(it.frame_to_command_ms(), 0) << "iteration " << it.iteration();
    EXPECT_LT(it.frame_to_command_ms(), 10000) << "iteration " << it.iteration();
    EXPECT_GE(it.frame_to_command_ms(), it.frame_receipt_ms() + it.dfd_ms()) << "iteration " << it.iteration();
    EXPECT_GT(it.servo_compute_ms(), 0) << "iteration " << it.iteration();
    EXPECT_GT(it.dfd_compute_ms(), 0) << "iteration " << it.iteration();
  }
  t_.Find("servo")->Kill();
  auto fin = c.WaitReply(id, 60s);
  ASSERT_FALSE(fin.ok());
  EXPECT_EQ(fin.status().code(), StatusCode::kFailed);
  EXPECT_NE(fin.status().message().find("'servo' disappeared"), std::string::npos) << fin.status().message();
  EXPECT_NE(fin.status().message().find("stage stopped in"), std::string::npos);
  std::printf("fault reply: %s\n", fin.status().message().c_str());

  // Restart the servo: a new run converges without a new teach (the
  // supervisor gives the new servo the taught desired image).
  Process& again = t_.Start("servo");
  ASSERT_TRUE(t_.WaitHealthy("servo", 60s)) << again.Log();
  req.kind(msg::SUP_POSITION);
  req.move_to_start(true);
  req.start_offset(dds::ToMsg(Pose6{2, 1, 10, 0, 0, 0.5 * kDegToRad}));
  auto pos = RunToEnd(c, req, 300s);
  ASSERT_TRUE(pos.ok()) << pos.status().ToString();
  EXPECT_TRUE(pos->converged()) << pos->status().message();
  const std::string sup_log = t_.Find("supervisor")->Log();
  EXPECT_NE(sup_log.find("its desired image was sent again"), std::string::npos) << sup_log;
}

}  // namespace
}  // namespace semvs::testing
