// Service-level (issue 15, item 2): the supervisor's G-peak and z step sizes
// use the optics dfd learned (rt/semvs/dfd/model), not a given aperture.
// No aperture is configured anywhere but imaging's scenario: with learning
// off and none configured the teach is refused; a configured aperture is the
// explicit fallback; by default the teach has dfd learn the optics (a
// training sweep) and the G-peak steps follow the learned depth of field.
// The scenario's aperture (90 µm) is read only to score the learned one.
#include <cstdio>

#include "supervisor_test_util.h"

namespace semvs::testing {
namespace {

// stage, imaging (thesis-sem-1000x), dfd, servo.
void StartServices(ServiceTest& t) {
  for (const char* s : {"stage", "imaging", "dfd", "servo"}) {
    std::vector<std::string> args;
    if (std::string(s) == "imaging") args = {"--scenario", "thesis-sem-1000x"};
    Process& p = t.Start(s, args);
    ASSERT_TRUE(t.WaitHealthy(s, 60s)) << p.Log();
  }
}

// A supervisor with `extra` options; waits until it is healthy.
Process& StartSupervisor(ServiceTest& t, const std::vector<std::string>& extra) {
  std::vector<std::string> args = {"--set", "report_dir=" + t.log_dir(), "--set", "teach_depth_map=off"};
  args.insert(args.end(), extra.begin(), extra.end());
  Process& sup = t.Start("supervisor", args);
  EXPECT_TRUE(t.WaitHealthy("supervisor", 60s)) << sup.Log();
  return sup;
}

// Stops `sup` and waits until its health is gone (the next one is then the one healthy).
void StopSupervisor(ServiceTest& t, Process& sup) {
  EXPECT_EQ(sup.Stop(), 0) << sup.Log();
  EXPECT_TRUE(t.health().WaitGone("supervisor", 20s));
}

msg::SupervisorRequest TeachRequest() {
  msg::SupervisorRequest req;
  req.kind(msg::SUP_TEACH);
  return req;
}

TEST(SupervisorOptics, TeachRefusesWithoutOpticsFallsBackToConfiguredAndUsesTheLearnedModel) {
  ServiceTest t;
  StartServices(t);
  if (::testing::Test::HasFatalFailure()) return;
  SupClient c(t.participant(), dds::topics::kSupervisorRequest);

  // Neither a learned model (learning off) nor a configured aperture: refused, nothing moved.
  {
    Process& sup = StartSupervisor(t, {"--set", "teach_learn_optics=off"});
    auto r = RunToEnd(c, TeachRequest(), 120s);
    ASSERT_FALSE(r.ok()) << "a teach without optics must fail";
    EXPECT_NE(r.status().message().find("no optics for the G-peak and z step sizes"), std::string::npos)
        << r.status().message();
    EXPECT_NE(r.status().message().find("aperture_radius_um is not configured"), std::string::npos)
        << r.status().message();
    StopSupervisor(t, sup);
  }
  // The explicit fallback: a configured aperture, said to be one.
  {
    Process& sup = StartSupervisor(t, {"--set", "teach_learn_optics=off", "--set", "aperture_radius_um=120",
                                       "--set", "teach_g_peak=false"});
    auto r = RunToEnd(c, TeachRequest(), 120s);
    ASSERT_TRUE(r.ok()) << r.status().ToString() << sup.Log();
    EXPECT_EQ(r->optics_source().rfind("configured: aperture_radius_um 120", 0), 0u) << r->optics_source();
    EXPECT_DOUBLE_EQ(r->optics_aperture_radius_um(), 120);
    EXPECT_EQ(r->optics_aperture_radius_std_um(), 0);
    StopSupervisor(t, sup);
  }
  // Default: dfd learns the optics at teach; the G-peak steps are 0.15 of its depth of field.
  Process& sup = StartSupervisor(t, {});
  auto r = RunToEnd(c, TeachRequest(), 300s);
  ASSERT_TRUE(r.ok()) << r.status().ToString() << sup.Log();
  std::printf("teach: %s\n", r->status().message().c_str());
  EXPECT_EQ(r->optics_source().rfind("learned: rt/semvs/dfd/model", 0), 0u) << r->optics_source();
  // The simulator's aperture (90 um) is the yardstick only: within 5 % on the relief (the membrane at
  // 1000x, whose clipped wrinkle edges read it 10 % low until the blur match left them out).
  EXPECT_NEAR(r->optics_aperture_radius_um(), 90, 0.05 * 90);
  EXPECT_GT(r->optics_aperture_radius_std_um(), 0);
  const double dof = r->optics_depth_of_field_um();
  EXPECT_GT(dof, 0);
  char steps[96];
  std::snprintf(steps, sizeof steps, "G sampled at +-%.2f, +-%.2f um", 0.15 * dof, 0.3 * dof);
  EXPECT_NE(r->status().message().find(steps), std::string::npos) << r->status().message();
  EXPECT_NE(r->status().message().find("G peaks"), std::string::npos) << r->status().message();
}

}  // namespace
}  // namespace semvs::testing
