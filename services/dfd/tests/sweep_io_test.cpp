// SweepIo against a real semvs-stage on a private domain. The frames are
// fed by the test as a lagging camera would deliver them: each stamped with
// the stage z read some frames earlier, the way frames queued behind a slow
// estimator arrive after the move that made them stale.
#include <gtest/gtest.h>

#include <deque>
#include <future>
#include <thread>

#include "semvs/dds/convert.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"
#include "sweep_io.h"

namespace semvs::testing {
namespace {

using namespace std::chrono_literals;

constexpr size_t kLagFrames = 20;  // frames between the pose a frame shows and its arrival

// A sweep begun before any frame carried a stage pose (frames scanned before
// imaging heard from the stage) still checks each capture against its pose:
// the start z comes from a frame before the first move. Without it, the
// first frame past the sequence rule was taken, stamped at the old z.
TEST(DfdSweepIo, AFrameStampedBeforeTheMoveIsNotTakenWhenTheSweepBeganWithoutAPose) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  auto states = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  msg::StageState st;
  ASSERT_TRUE(states->WaitTake(&st, 10s));
  const double z0 = st.pose().z_um();

  dds::Dispatcher dispatcher;
  dfd::SweepIo io(t.participant(), dispatcher, 30, 10);
  std::thread loop([&] { dispatcher.Run(); });
  std::promise<void> begun;
  dispatcher.Post([&] {
    io.Begin(10);  // no frame seen yet: no start pose
    begun.set_value();
  });
  begun.get_future().wait();

  std::vector<dfd::Captured> got;
  auto drive = std::async(std::launch::async, [&] {
    return io.Drive(dfd::SweepPlan{10, 10, 1}, std::atomic<bool>(false),
                    [&](double, dfd::Captured&& c) { got.push_back(std::move(c)); });
  });
  std::deque<double> shown(kLagFrames, z0);  // the poses of frames still in flight
  uint64_t seq = 0;
  while (drive.wait_for(0ms) != std::future_status::ready) {
    // One frame per stage state or per 5 ms, whichever comes first (the camera's pace).
    if (states->WaitTake(&st, 5ms)) shown.push_back(st.pose().z_um());
    else shown.push_back(shown.back());
    auto f = std::make_shared<Frame>();
    f->seq = ++seq;
    f->stage_pose = Pose6{};
    f->stage_pose->z_um = shown.front();
    shown.pop_front();
    dispatcher.Post([&io, f] {
      dfd::EstimatorOutput out;
      out.status = Refused("no focus information (test frame)");
      io.OnFrame(dds::FrameRef{*f}, out);
    });
    ASSERT_LT(seq, 100000u) << "the sweep never ended";
  }
  const dfd::SweepResult r = drive.get();
  dispatcher.Stop();
  loop.join();
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_TRUE(r.back.ok()) << r.back.ToString();
  ASSERT_EQ(got.size(), 1u);
  ASSERT_TRUE(got[0].frame.stage_pose);
  EXPECT_NEAR(got[0].frame.stage_pose->z_um, z0 + 10, 2.5) << "a frame of the old pose was taken";
  ASSERT_TRUE(io.start_z());
  EXPECT_NEAR(*io.start_z(), z0, 0.5);
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

}  // namespace
}  // namespace semvs::testing
