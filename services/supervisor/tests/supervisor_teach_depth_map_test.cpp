// Service-level: teach → depth map → position without truth inputs (issue 15).
// Every service a separate process on a private domain; nothing of the
// scenario is handed to servo, dfd or supervisor (no height map file, no
// aperture): the height map is measured at teach by dfd's focus sweep and the
// servo builds its desired image on it (height_map_source=topic). The
// simulator's pose is read only to score the result (the reply's final error).
#include <filesystem>
#include <fstream>
#include <iterator>

#include "supervisor_test_util.h"

namespace semvs::testing {
namespace {

class SupervisorTeachDepthMap : public ::testing::Test {
 protected:
  // stage, imaging (thesis-sem-1000x), dfd (unless !with_dfd), servo taking
  // maps from the topic, supervisor with `extra`.
  void Start(bool with_dfd, const std::vector<std::string>& extra) {
    std::vector<std::string> services{"stage", "imaging", "servo"};
    if (with_dfd) services.insert(services.begin() + 2, "dfd");
    for (const auto& s : services) {
      std::vector<std::string> args;
      if (s == "imaging") args = {"--scenario", "thesis-sem-1000x"};
      if (s == "servo") args = {"--set", "height_map_source=topic"};
      Process& p = t_.Start(s, args);
      ASSERT_TRUE(t_.WaitHealthy(s, 60s)) << p.Log();
    }
    std::vector<std::string> args = {"--set", "report_dir=" + t_.log_dir(), "--set", "max_iterations=150"};
    args.insert(args.end(), extra.begin(), extra.end());
    Process& sup = t_.Start("supervisor", args);
    ASSERT_TRUE(t_.WaitHealthy("supervisor", 60s)) << sup.Log();
  }
  ServiceTest t_;
};

TEST_F(SupervisorTeachDepthMap, TeachMeasuresTheMapAndPositionCorrectsTiltWithoutTruth) {
  // `scenario` only labels the report (and picks the thesis row beside it).
  Start(true, {"--set", "teach_depth_map=on", "--set", "scenario=thesis-sem-1000x"});
  if (HasFatalFailure()) return;
  SupClient c(t_.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  auto taught = RunToEnd(c, req, 600s);
  ASSERT_TRUE(taught.ok()) << taught.status().ToString() << "\n" << t_.Find("supervisor")->Log();
  ASSERT_EQ(taught->status().code(), msg::REPLY_OK) << taught->status().message();
  std::printf("teach: %s\n", taught->status().message().c_str());
  EXPECT_TRUE(taught->height_map_measured());
  EXPECT_EQ(taught->height_map_frames(), 41u);
  EXPECT_GE(taught->height_map_coverage(), 0.9);
  EXPECT_GT(taught->height_map_sweep_s(), 0);
  // The servo's own words: its desired image is built on the measured map.
  EXPECT_NE(taught->height_map_source().find("rt/semvs/dfd/depth_map (frame "), std::string::npos)
      << taught->height_map_source();
  EXPECT_FALSE(taught->camera_t_stage_source().empty());

  // Tilt is observable only through the relief: 0.2° and −0.3° must be
  // corrected, not held (without a map the servo holds them at the start).
  const double tilt_deg = 0.02;
  auto pos = RunToEnd(c, Position({3, -2, 20, 0.2 * kDegToRad, -0.3 * kDegToRad, 1.0 * kDegToRad}), 600s);
  ASSERT_TRUE(pos.ok()) << pos.status().ToString();
  EXPECT_TRUE(pos->converged()) << pos->status().message();
  const Pose6 e = dds::FromMsg(pos->final_error());
  std::printf("final error: %s\n", e.ToStringDegrees().c_str());
  ExpectWithin(e, 0.2, 5.0, 0.01);
  EXPECT_LT(std::abs(e.rx_rad), 3 * tilt_deg * kDegToRad);
  EXPECT_LT(std::abs(e.ry_rad), 3 * tilt_deg * kDegToRad);
  // The run's report names the measured map among its priors.
  const std::string msg = pos->status().message();
  const size_t at = msg.find("report ");
  ASSERT_NE(at, std::string::npos) << msg;
  std::ifstream html(msg.substr(at + 7));
  const std::string page((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  EXPECT_NE(page.find("measured at teach (dfd focus sweep"), std::string::npos);
  EXPECT_NE(page.find("simulated SEM"), std::string::npos);
}

TEST_F(SupervisorTeachDepthMap, TeachRefusesWhenAMapIsAskedForAndDfdIsMissing) {
  Start(false, {"--set", "teach_depth_map=on", "--set", "required=[stage, imaging, servo]"});
  if (HasFatalFailure()) return;
  SupClient c(t_.participant(), dds::topics::kSupervisorRequest);
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  auto r = c.Call(req, 40s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("teach_depth_map is on but the dfd service is not running"), std::string::npos)
      << r.status().message();
}

}  // namespace
}  // namespace semvs::testing
