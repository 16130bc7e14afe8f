// Service-level test of the pose law (the supervisor's second mode): x, y, θz
// from the tracker service's pose estimates, z by gradient — all services as
// separate processes. Refused while the tracker is not running.
#include <cstdio>

#include "supervisor_test_util.h"

namespace semvs::testing {
namespace {

TEST(SupervisorPose, RefusedWithoutTrackerThenConvergesOnTheTrackersPose) {
  ServiceTest t;
  StartPipeline(t);
  if (::testing::Test::HasFatalFailure()) return;
  SupClient c(t.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  auto taught = RunToEnd(c, req, 180s);
  ASSERT_TRUE(taught.ok()) << taught.status().ToString();

  msg::SupervisorRequest pos = Position({3, -2, 20, 0, 0, 1.0 * kDegToRad}, msg::SUP_MODE_UNSET, /*coarse=*/true,
                                        static_cast<msg::SupervisorLaw>(9));
  auto bad = c.Call(pos, 20s);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("law must be"), std::string::npos) << bad.status().message();

  pos.law(msg::SUP_LAW_POSE);
  auto missing = c.Call(pos, 40s);  // after the 15 s discovery window
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("'tracker' is not running"), std::string::npos)
      << missing.status().message();

  Process& tracker = t.Start("tracker", {});
  ASSERT_TRUE(t.WaitHealthy("tracker", 60s)) << tracker.Log();
  auto done = RunToEnd(c, pos, 300s);
  ASSERT_TRUE(done.ok()) << done.status().ToString();
  EXPECT_TRUE(done->converged()) << done->status().message();
  const Pose6 e = dds::FromMsg(done->final_error());
  ExpectWithin(e, 0.2, 5.0, 0.02);
  std::printf("pose law: %u iterations, %.2f s, final error x %.4f y %.4f z %.3f um rz %.5f deg\n  %s\n",
              done->iterations(), done->wall_s(), e.x_um, e.y_um, e.z_um, e.rz_rad / kDegToRad,
              done->status().message().c_str());
}

}  // namespace
}  // namespace semvs::testing
