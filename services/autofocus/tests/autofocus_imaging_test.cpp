// semvs-autofocus against the real semvs-imaging process (sim backend, the
// chessboard rig at 1000x): request → progress → reply, and the column's
// effective focus (reported by the simulator in the frame metadata) ends
// within a quarter of the depth of field of the truth (W* = 10 mm at the goal).
#include <gtest/gtest.h>

#include "Autofocus.h"
#include "AutofocusPubSubTypes.h"
#include "Imaging.h"
#include "ImagingPubSubTypes.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::autofocus {
namespace {

using namespace std::chrono_literals;

TEST(AutofocusWithImagingService, ClosedLoopFocusesTheSimulatedColumn) {
  testing::ServiceTest t;
  auto& imaging = t.Start("imaging", {"--scenario", "calibration-rig", "--set", "follow_stage=false"});
  auto& af = t.Start("autofocus");
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("autofocus")) << af.Log();

  dds::Client<msg::ColumnCommand, msg::ColumnReply> column(t.participant(), dds::topics::kImagingCommand);
  msg::ColumnCommand set;
  set.kind(msg::COLUMN_SET_WORKING_DISTANCE);
  set.value(10.3);  // 300 um (6 DoF) out of focus
  auto set_rep = column.Call(set, 10s);
  ASSERT_TRUE(set_rep.ok()) << set_rep.status().ToString() << imaging.Log();

  auto progress = t.participant().MakeReader<msg::AutofocusProgress>(dds::topics::kAutofocusProgress,
                                                                    dds::qos::kCommand);
  dds::Client<msg::AutofocusRequest, msg::AutofocusReply> client(t.participant(), dds::topics::kAutofocusRequest);
  ASSERT_TRUE(progress->WaitForMatch(1, 10s));
  msg::AutofocusRequest req;
  req.method("closed-loop");
  req.wd_min_mm(9.5);
  req.wd_max_mm(10.5);
  uint64_t id = 0;
  auto accepted = client.Call(req, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString() << af.Log();
  auto rep = client.WaitReply(id, 120s);
  ASSERT_TRUE(rep.ok()) << rep.status().ToString() << af.Log() << imaging.Log();
  EXPECT_EQ(rep->status().code(), msg::REPLY_OK) << rep->status().message();
  EXPECT_LE(rep->images(), 15u);

  int progress_samples = 0;
  msg::AutofocusProgress p;
  while (progress_samples < static_cast<int>(rep->images()) && progress->WaitTake(&p, 5s))
    if (p.request_id() == id) ++progress_samples;
  EXPECT_EQ(progress_samples, static_cast<int>(rep->images()));

  // Where the focal plane really is: the simulator reports it in the frame.
  dds::Client<msg::GrabRequest, msg::ColumnReply> grab(t.participant(), dds::topics::kImagingGrab);
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  msg::GrabRequest g;
  g.count(1);
  const uint64_t gid = grab.Send(&g, 10s);
  ASSERT_NE(gid, 0u);
  msg::Frame f;
  bool got = false;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (!got && std::chrono::steady_clock::now() < deadline)
    got = frames->WaitTake(&f, 1s) && f.request_id() == gid;
  ASSERT_TRUE(got);
  const double dof_um = 2.0 * f.pixel_size_um() * 10.0 * 1e3 / 90.0;  // eq. 1.2, R_a = 90 um
  EXPECT_LT(std::abs(f.working_distance_mm() - 10.0) * 1e3, 0.25 * dof_um)
      << "final WD " << f.working_distance_mm() << " mm, reply " << rep->working_distance_mm();
  EXPECT_EQ(af.Stop(), 0) << af.Log();
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
}

}  // namespace
}  // namespace semvs::autofocus
