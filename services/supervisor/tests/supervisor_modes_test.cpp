// Service-level tests of the supervisor's run modes and request options:
// continuous (velocity streaming) against step mode from the same offset,
// and the request's `coarse` reaching the servo only after the depth stage.
#include <cstdio>
#include <vector>

#include "supervisor_test_util.h"

namespace semvs::testing {
namespace {

class SupervisorModes : public ::testing::Test {
 protected:
  ServiceTest t_;
};

// The same 3 µm, −2 µm, 20 µm out of focus, 1° about z as the step-mode test:
// a step run, then a continuous run from the same offset (the step run ends
// at the goal). Both must converge; the figures are printed side by side.
TEST_F(SupervisorModes, ContinuousConvergesFromTheSmallOffsetLikeStep) {
  StartPipeline(t_);
  if (HasFatalFailure()) return;
  SupClient c(t_.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  auto taught = RunToEnd(c, req, 180s);
  ASSERT_TRUE(taught.ok()) << taught.status().ToString();

  // An unknown mode is refused at once, nothing moves.
  auto bad = c.Call(Position({}, static_cast<msg::SupervisorMode>(5)), 20s);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kRefused);
  EXPECT_NE(bad.status().message().find("mode must be"), std::string::npos) << bad.status().message();

  const Pose6 offset{3, -2, 20, 0, 0, 1.0 * kDegToRad};
  auto step = RunToEnd(c, Position(offset, msg::SUP_MODE_STEP), 300s);
  ASSERT_TRUE(step.ok()) << step.status().ToString();
  EXPECT_TRUE(step->converged()) << step->status().message();
  // Continuous mode streams a frame every loop period (~18 ms) and takes
  // about twice the step mode's iterations (109 measured): the pipeline's
  // 120-iteration guard is too tight for it, so this run allows 300.
  msg::SupervisorRequest cont_req = Position(offset, msg::SUP_MODE_CONTINUOUS);
  cont_req.max_iterations(300);
  auto cont = RunToEnd(c, cont_req, 300s);
  ASSERT_TRUE(cont.ok()) << cont.status().ToString();
  EXPECT_TRUE(cont->converged()) << cont->status().message();
  EXPECT_NE(cont->status().message().find("continuous mode"), std::string::npos) << cont->status().message();
  const Pose6 e = dds::FromMsg(cont->final_error());
  // The final error is where the stage came to rest after the stop.
  ExpectWithin(e, 0.2, 5.0, 0.01);
  const Pose6 es = dds::FromMsg(step->final_error());
  std::printf("step:       %u iterations, %.2f s, final error x %.4f y %.4f z %.3f um rz %.5f deg\n",
              step->iterations(), step->wall_s(), es.x_um, es.y_um, es.z_um, es.rz_rad / kDegToRad);
  std::printf("continuous: %u iterations, %.2f s, final error x %.4f y %.4f z %.3f um rz %.5f deg\n  %s\n",
              cont->iterations(), cont->wall_s(), e.x_um, e.y_um, e.z_um, e.rz_rad / kDegToRad,
              cont->status().message().c_str());

  // The stage is at rest after a continuous run (zero velocity, then stop).
  auto state = t_.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  msg::StageState st;
  ASSERT_TRUE(state->WaitTake(&st, 10s));
  EXPECT_NE(st.motion(), msg::MOTION_MOVING);
}

// With `coarse`, the servo's phase-correlation alignment runs (its outputs
// say "coarse") — and never before the depth stage has ended: every coarse
// output is stamped after the supervisor's last depth-stage status.
TEST_F(SupervisorModes, CoarseReachesTheServoOnlyAfterTheDepthStage) {
  StartPipeline(t_);
  if (HasFatalFailure()) return;
  SupClient c(t_.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  ASSERT_TRUE(RunToEnd(c, req, 180s).ok());
  auto status = t_.participant().MakeReader<msg::SupervisorStatus>(dds::topics::kSupervisorStatus, dds::qos::kCommand);
  auto servo = t_.participant().MakeReader<msg::ServoOutput>(dds::topics::kServoOutput, dds::qos::kImageReliable);
  ASSERT_TRUE(status->WaitForMatch(1, 20s));
  ASSERT_TRUE(servo->WaitForMatch(1, 20s));

  // 10 µm in x (dozens of pixels) and 2° about z: above the coarse triggers.
  // Both topics keep a few samples only: drain them while the run goes on.
  auto stamp_s = [](const msg::Time& t) { return t.sec() + 1e-9 * t.nanosec(); };
  double last_depth_s = 0;
  int depth_statuses = 0;
  std::vector<double> coarse_s;
  auto drain = [&] {
    msg::SupervisorStatus s;
    dds::SampleInfo info;
    while (status->TakeNext(&s, &info))
      if (info.valid_data && s.phase().rfind("depth", 0) == 0) {
        last_depth_s = std::max(last_depth_s, stamp_s(s.header().stamp()));
        ++depth_statuses;
      }
    msg::ServoOutput o;
    while (servo->TakeNext(&o, &info))
      if (info.valid_data && o.message() == "coarse") coarse_s.push_back(stamp_s(o.header().stamp()));
  };
  uint64_t id = 0;
  auto accepted = c.Call(Position({10, -4, 20, 0, 0, 2.0 * kDegToRad}, msg::SUP_MODE_STEP, /*coarse=*/true), 20s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  Result<msg::SupervisorReply> pos = Timeout("no final reply within 150 s");
  const auto deadline = std::chrono::steady_clock::now() + 150s;
  while (std::chrono::steady_clock::now() < deadline) {
    drain();
    pos = c.WaitReply(id, 50ms);
    if (pos.ok() || pos.status().code() != StatusCode::kTimeout) break;
  }
  drain();
  ASSERT_TRUE(pos.ok()) << pos.status().ToString();
  EXPECT_TRUE(pos->converged()) << pos->status().message();
  ASSERT_GT(depth_statuses, 0);
  ASSERT_FALSE(coarse_s.empty()) << "the servo never took a coarse step";
  for (double t : coarse_s) EXPECT_GT(t, last_depth_s) << "a coarse step during the depth stage";
  std::printf("coarse run: %u iterations, %.2f s, %zu coarse steps after %d depth iterations\n", pos->iterations(),
              pos->wall_s(), coarse_s.size(), depth_statuses);
}

}  // namespace
}  // namespace semvs::testing
