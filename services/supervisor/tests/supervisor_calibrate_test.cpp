// Service-level test of SUP_CALIBRATE: the supervisor refuses it while
// semvs-calibration is not running, then forwards it (calibration drives the
// stage through its rig poses and grabs from imaging, the simulator showing
// the calibration rig) and replies with the summary; the stage is back where
// it was.
#include <chrono>
#include <cstdio>

#include "supervisor_test_util.h"

namespace semvs::testing {
namespace {

TEST(SupervisorCalibrate, RefusedWithoutCalibrationThenForwardedWithSummary) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  Process& imaging = t.Start("imaging", {"--scenario", "calibration-rig", "--set", "streaming=false"});
  ASSERT_TRUE(t.WaitHealthy("stage", 60s)) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging", 60s)) << imaging.Log();
  // Calibration needs neither servo nor dfd.
  Process& sup = t.Start("supervisor", {"--set", "report_dir=" + t.log_dir(), "--set", "required=[stage, imaging]"});
  ASSERT_TRUE(t.WaitHealthy("supervisor", 60s)) << sup.Log();
  SupClient c(t.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_CALIBRATE);
  auto refused = c.Call(req, 40s);  // after the 15 s discovery window
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kRefused);
  EXPECT_NE(refused.status().message().find("'calibration' is not running"), std::string::npos)
      << refused.status().message();

  auto state = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  msg::StageState before;
  ASSERT_TRUE(state->WaitTake(&before, 10s));

  Process& cal = t.Start("calibration", {"--backend", "topics", "--store", t.log_dir() + "/calibration.json", "--set",
                                         "views=4"});
  ASSERT_TRUE(t.WaitHealthy("calibration", 60s)) << cal.Log();
  auto done = RunToEnd(c, req, 170s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << cal.Log();
  EXPECT_EQ(done->status().code(), msg::REPLY_OK);
  const std::string& m = done->status().message();
  std::printf("calibrate reply (%.1f s): %s\n", done->wall_s(), m.c_str());
  EXPECT_NE(m.find("parallel model"), std::string::npos) << m;  // the rig scenario's projection
  EXPECT_NE(m.find("over 4 views"), std::string::npos) << m;
  EXPECT_NE(m.find("rms"), std::string::npos) << m;
  // p = k·M at 512 px (the rig's pixel size, as in the calibration service test).
  const double truth = 0.00897 * 1000 * 512 / 1024.0;
  double px = 0;
  ASSERT_EQ(std::sscanf(m.c_str() + m.find("p = ") + 4, "%lf", &px), 1) << m;
  EXPECT_NEAR(px, truth, 1e-3 * truth) << m;

  // The reply and the stage's state travel on different topics: the latest
  // state sample may still predate the move back (in fast time mode a move
  // completes within one 100 Hz tick). Wait for the state to show the stage
  // back at its start pose; never reaching it within 10 s fails.
  const Vector6d start = dds::FromMsg(before.pose()).AsVector();
  Vector6d d = Vector6d::Constant(1e9);
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  msg::StageState after;
  while (std::chrono::steady_clock::now() < deadline && !(d.head<3>().cwiseAbs().maxCoeff() < 0.05 &&
                                                          d.tail<3>().cwiseAbs().maxCoeff() < 1e-5)) {
    if (state->WaitTake(&after, 1s)) d = dds::FromMsg(after.pose()).AsVector() - start;
  }
  EXPECT_LT(d.head<3>().cwiseAbs().maxCoeff(), 0.05) << "stage not back at its start pose";
  EXPECT_LT(d.tail<3>().cwiseAbs().maxCoeff(), 1e-5);
}

}  // namespace
}  // namespace semvs::testing
