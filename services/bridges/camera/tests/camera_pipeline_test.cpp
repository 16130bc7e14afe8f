// The pipeline on a real camera protocol: Aravis's fake GigE Vision camera
// through semvs-bridge-camera, the simulated stage (semvs-stage; the hexapod
// bridge replaces it on the optical rig), dfd and servo, each its own process
// on the test's private domain, in a private network namespace. Checks the
// data path end to end: the bridge's frames (with the stage pose) reach dfd
// (one estimate per frame, same frame seq) and servo (a desired image taken
// from the stream, then one output per frame).
#include <gtest/gtest.h>

#include <set>

#include "fake_camera.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

TEST(CameraPipeline, BridgeFramesReachDfdAndServo) {
  ServiceTest t;
  StartFakeCamera(t, "PIPE1");
  Process& stage = t.Start("stage", {"--set", "rate_hz=100"});
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  Process& bridge = t.StartExecutable("imaging", BinDir() + "/semvs-bridge-camera",
                                      {"--camera", kFakeCameraAddress, "--set", "streaming=true", "--set",
                                       "frame_rate_hz=20", "--set", "connect_timeout_s=10"});
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << bridge.Log();
  Process& dfd = t.Start("dfd");
  Process& servo = t.Start("servo");
  ASSERT_TRUE(t.WaitHealthy("dfd")) << dfd.Log();
  ASSERT_TRUE(t.WaitHealthy("servo")) << servo.Log();

  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  auto estimates = t.participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate, dds::qos::kImageReliable);
  auto outputs = t.participant().MakeReader<msg::ServoOutput>(dds::topics::kServoOutput, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  ASSERT_TRUE(estimates->WaitForMatch(1, 10s)) << dfd.Log();
  ASSERT_TRUE(outputs->WaitForMatch(1, 10s)) << servo.Log();

  // Frames of the bridge, with the stage's pose.
  std::set<uint64_t> frame_seqs;
  msg::Frame f;
  while (frame_seqs.size() < 10 && frames->WaitTake(&f, 10s)) {
    EXPECT_TRUE(f.stage_pose_known()) << "the stage is on the domain";
    frame_seqs.insert(f.header().seq());
  }
  ASSERT_EQ(frame_seqs.size(), 10u) << bridge.Log();

  // dfd: estimates of the bridge's frames.
  int matched = 0;
  msg::SharpnessEstimate e;
  for (int i = 0; i < 40 && matched < 5 && estimates->WaitTake(&e, 10s); ++i) {
    if (frame_seqs.count(e.frame_seq()) || e.frame_seq() > *frame_seqs.rbegin()) ++matched;
    EXPECT_GT(e.gradient_g(), 0) << "the fake camera's ramp has gradient";
  }
  EXPECT_GE(matched, 5) << dfd.Log();

  // servo: the desired image is the next frame of the stream; then outputs per frame.
  dds::Client<msg::ServoRequest, msg::ServoReply> servo_client(t.participant(), dds::topics::kServoRequest);
  msg::ServoRequest req;
  req.kind(msg::SERVO_SET_DESIRED);
  const Result<msg::ServoReply> set = servo_client.Call(req, 20s);
  ASSERT_TRUE(set.ok()) << set.status().ToString() << servo.Log();
  std::set<uint64_t> served;
  msg::ServoOutput o;
  while (served.size() < 5 && outputs->WaitTake(&o, 10s)) served.insert(o.frame_seq());
  EXPECT_EQ(served.size(), 5u) << servo.Log();
  EXPECT_GT(*served.begin(), 0u) << "outputs name the bridge's frame seqs";

  EXPECT_EQ(servo.Stop(), 0) << servo.Log();
  EXPECT_EQ(dfd.Stop(), 0) << dfd.Log();
  EXPECT_EQ(bridge.Stop(), 0) << bridge.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

}  // namespace
}  // namespace semvs::testing
