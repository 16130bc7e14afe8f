// The optical rig of deploy/lab-optical.yaml with both bridges on real
// protocol peers: Aravis's fake GigE Vision camera through
// semvs-bridge-camera, the GCS hexapod emulator (tests/bridges/gcs_emulator.py,
// written from PI's command reference) through semvs-bridge-hexapod, and
// dfd and servo — each its own process on the test's private domain, in a
// private network namespace. Checks the data path end to end: frames reach
// dfd and servo, and a stage command reaches the controller as GCS `MOV`,
// with the bridge's state then on the camera's frames.
#include <gtest/gtest.h>

#include <cmath>

#include "fake_camera.h"
#include "gcs_emulator_process.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

TEST(RigPipeline, CameraAndHexapodBridgesOnTheirProtocolPeers) {
  ServiceTest t;
  StartFakeCamera(t, "RIG1");
  bridges::testing::GcsEmulator emu({}, t.log_dir());
  Process& hexapod = t.StartExecutable(
      "stage", BinDir() + "/semvs-bridge-hexapod",
      {"--set", "gcs.port=" + std::to_string(emu.port()), "--set", "gcs.poll_hz=100", "--set", "gcs.move_velocity=2"});
  ASSERT_TRUE(t.WaitHealthy("stage", 30s)) << hexapod.Log();
  Process& camera = t.StartExecutable("imaging", BinDir() + "/semvs-bridge-camera",
                                      {"--camera", kFakeCameraAddress, "--set", "streaming=true", "--set",
                                       "frame_rate_hz=20", "--set", "connect_timeout_s=10"});
  ASSERT_TRUE(t.WaitHealthy("imaging", 30s)) << camera.Log();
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

  // Frames reach dfd: estimates name the camera's frames.
  msg::SharpnessEstimate e;
  ASSERT_TRUE(estimates->WaitTake(&e, 20s)) << dfd.Log() << camera.Log();
  EXPECT_GT(e.gradient_g(), 0);
  // Frames reach servo: a desired image from the stream, then outputs.
  dds::Client<msg::ServoRequest, msg::ServoReply> servo_client(t.participant(), dds::topics::kServoRequest);
  msg::ServoRequest sreq;
  sreq.kind(msg::SERVO_SET_DESIRED);
  ASSERT_TRUE(servo_client.Call(sreq, 20s).ok()) << servo.Log();
  msg::ServoOutput o;
  ASSERT_TRUE(outputs->WaitTake(&o, 20s)) << servo.Log();

  // A stage command reaches the controller; the camera's frames then carry
  // the pose the hexapod bridge reports.
  emu.Clear();
  dds::Client<msg::StageCommand, msg::StageReply> stage(t.participant(), dds::topics::kStageCommand);
  msg::StageCommand c;
  c.kind(msg::STAGE_MOVE_RELATIVE);
  c.target(dds::ToMsg(Pose6{120, -40, 0, 0, 0, 0}));
  uint64_t id = 0;
  auto r = stage.Call(c, 20s, &id);
  ASSERT_TRUE(r.ok()) << r.status().ToString() << hexapod.Log();
  while (r.ok() && r->phase() == msg::STAGE_REPLY_ACCEPTED) r = stage.WaitReply(id, 30s);
  ASSERT_TRUE(r.ok()) << r.status().ToString() << hexapod.Log();
  EXPECT_EQ(r->phase(), msg::STAGE_REPLY_DONE);
  ASSERT_EQ(emu.Sent("MOV ").size(), 1u) << hexapod.Log();
  EXPECT_NEAR(emu.Positions()[0], 0.120, 1e-6);  // mm on the controller
  bool seen = false;
  msg::Frame f;
  for (int i = 0; i < 100 && !seen && frames->WaitTake(&f, 10s); ++i)
    seen = f.stage_pose_known() && std::abs(f.stage_pose().x_um() - 120) < 0.01 &&
           std::abs(f.stage_pose().y_um() + 40) < 0.01;
  EXPECT_TRUE(seen) << "no camera frame carried the moved stage pose\n" << camera.Log();

  EXPECT_EQ(servo.Stop(), 0) << servo.Log();
  EXPECT_EQ(dfd.Stop(), 0) << dfd.Log();
  EXPECT_EQ(camera.Stop(), 0) << camera.Log();
  EXPECT_EQ(hexapod.Stop(), 0) << hexapod.Log();
}

}  // namespace
}  // namespace semvs::testing
