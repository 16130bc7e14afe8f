// Service-level tests of semvs-dfd: a real process on a private domain; the
// test publishes frames and requests and waits on what crosses the wire, with
// timeouts (never sleeps).
#include <algorithm>
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <functional>

#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/imaging/sim.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

using namespace std::chrono_literals;
using DfdClient = dds::Client<msg::DfdRequest, msg::DfdReply>;
using ServoClient = dds::Client<msg::ServoRequest, msg::ServoReply>;

cv::Mat Texture(uint64_t seed, double blur_px) {
  cv::RNG rng(seed);
  cv::Mat n(256, 256, CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
  cv::GaussianBlur(n, n, cv::Size(), 0.8, 0.8, cv::BORDER_REFLECT);
  cv::Scalar mean, sd;
  cv::meanStdDev(n, mean, sd);
  n = (n - mean[0]) * (40.0 / sd[0]) + 128.0;
  if (blur_px > 0) cv::GaussianBlur(n, n, cv::Size(), blur_px, blur_px, cv::BORDER_REFLECT);
  cv::Mat out;
  n.convertTo(out, CV_8U);
  return out;
}

Frame MakeFrame(const cv::Mat& image, uint64_t seq) {
  Frame f;
  f.image = image;
  f.seq = seq;
  f.stamp_s = 0.1 * seq;
  f.pixel_size_um = 0.223;
  f.magnification = 1000;
  f.working_distance_mm = 10;
  f.dwell_time_us = 3.3;
  return f;
}

class DfdServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dfd_ = &t_.Start("dfd", {"--set", "prefilter=none"});
    ASSERT_TRUE(t_.WaitHealthy("dfd")) << dfd_->Log();
    frames_ = t_.participant().MakeWriter<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
    estimates_ = t_.participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate,
                                                                     dds::qos::kImageReliable);
    ASSERT_TRUE(frames_->WaitForMatch(1, 10s)) << dfd_->Log();
    ASSERT_TRUE(estimates_->WaitForMatch(1, 10s)) << dfd_->Log();
  }
  void TearDown() override { EXPECT_EQ(dfd_->Stop(), 0) << dfd_->Log(); }

  void Send(const cv::Mat& image, uint64_t seq) { ASSERT_TRUE(frames_->Write(dds::ToMsg(MakeFrame(image, seq)))); }
  // The estimate of frame `seq` (earlier ones are skipped); nullopt on timeout.
  std::optional<msg::SharpnessEstimate> EstimateOf(uint64_t seq) {
    const auto deadline = dds::Clock::now() + 15s;
    msg::SharpnessEstimate e;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - dds::Clock::now());
      if (left.count() <= 0 || !estimates_->WaitTake(&e, left)) return std::nullopt;
      if (e.frame_seq() == seq) return e;
    }
  }

  ServiceTest t_;
  Process* dfd_ = nullptr;
  std::unique_ptr<dds::Writer<msg::Frame>> frames_;
  std::unique_ptr<dds::Reader<msg::SharpnessEstimate>> estimates_;
};

TEST_F(DfdServiceTest, FrameInSharpnessOutWithTheFrameId) {
  Send(Texture(1, 1.0), 41);
  auto e = EstimateOf(41);
  ASSERT_TRUE(e.has_value()) << dfd_->Log();
  EXPECT_EQ(e->status(), msg::REPLY_OK) << e->message();
  EXPECT_EQ(e->function(), "tenengrad");
  EXPECT_GT(e->gradient_g(), 0);
  EXPECT_DOUBLE_EQ(e->value(), e->gradient_g());  // tenengrad is G
  EXPECT_EQ(e->roi_width(), 256u);
  EXPECT_FALSE(e->sigma_valid());
  EXPECT_FALSE(e->depth_valid());
}

TEST_F(DfdServiceTest, TextureLessFrameSaysNoFocusInformation) {
  Send(cv::Mat(256, 256, CV_8U, cv::Scalar(128)), 7);
  auto e = EstimateOf(7);
  ASSERT_TRUE(e.has_value()) << dfd_->Log();
  EXPECT_EQ(e->status(), msg::REPLY_REFUSED);
  EXPECT_EQ(e->message().rfind("no focus information", 0), 0u) << e->message();
  // The service stays up and serves the next frame.
  Send(Texture(2, 1.0), 8);
  auto next = EstimateOf(8);
  ASSERT_TRUE(next.has_value());
  EXPECT_EQ(next->status(), msg::REPLY_OK);
}

TEST_F(DfdServiceTest, ChooseFunctionAndRefuseUnknownNames) {
  DfdClient client(t_.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_SET_FUNCTION);
  r.function(msg::DFD_FUNCTION_BRENNER);
  auto ok = client.Call(r, 10s);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->status().message(), "function brenner");
  for (msg::DfdFunction f : {msg::DFD_FUNCTION_UNSET, static_cast<msg::DfdFunction>(99)}) {
    r.function(f);
    auto bad = client.Call(r, 10s);
    ASSERT_FALSE(bad.ok());
    EXPECT_EQ(bad.status().code(), StatusCode::kRefused);
    EXPECT_NE(bad.status().message().find("unknown sharpness function"), std::string::npos) << bad.status().message();
  }
  Send(Texture(3, 1.0), 12);
  auto e = EstimateOf(12);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->function(), "brenner");
}

TEST_F(DfdServiceTest, ReferenceThenSigmaOfABlurredFrame) {
  DfdClient client(t_.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_SET_REFERENCE);
  uint64_t id = 0;
  auto accepted = client.Call(r, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  EXPECT_EQ(accepted->status().code(), msg::REPLY_ACCEPTED);
  Send(Texture(4, 0.0), 20);  // becomes the reference
  auto done = client.WaitReply(id, 10s);
  ASSERT_TRUE(done.ok()) << done.status().ToString();
  EXPECT_EQ(done->status().code(), msg::REPLY_OK);
  Send(Texture(4, 2.0), 21);
  auto e = EstimateOf(21);
  ASSERT_TRUE(e.has_value());
  ASSERT_TRUE(e->sigma_valid()) << e->message();
  EXPECT_NEAR(e->sigma_px(), 2.0, 0.3);
  EXPECT_NE(e->dg_dz_per_um(), 0.0);  // σ known → analytic L_G
}

TEST_F(DfdServiceTest, ModelStateIsTransientLocalAndSweepsAreValidated) {
  auto model = t_.participant().MakeReader<msg::DfdModel>(dds::topics::kDfdModel, dds::qos::kState);
  msg::DfdModel m;
  ASSERT_TRUE(model->WaitTake(&m, 10s)) << "late joiner got no model state";
  EXPECT_FALSE(m.trained());
  DfdClient client(t_.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_TRAIN_SWEEP);
  r.z_from_um(0);
  r.z_to_um(-10);
  r.z_step_um(1);
  auto bad = client.Call(r, 10s);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kRefused);
}

TEST_F(DfdServiceTest, DepthMapRequestsAreValidated) {
  DfdClient client(t_.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_DEPTH_MAP);
  r.z_from_um(-20);
  r.z_to_um(20);
  r.z_step_um(4);
  r.output_file("/tmp/depth.png");
  auto png = client.Call(r, 10s);
  ASSERT_FALSE(png.ok());
  EXPECT_EQ(png.status().code(), StatusCode::kRefused);
  EXPECT_NE(png.status().message().find(".tif"), std::string::npos) << png.status().message();
  r.output_file("");
  r.z_step_um(0.01);  // 4001 steps
  auto many = client.Call(r, 10s);
  ASSERT_FALSE(many.ok());
  EXPECT_NE(many.status().message().find("steps"), std::string::npos) << many.status().message();
  // Frames without a stage pose (this fixture's): no sweep can be taken.
  Send(Texture(5, 1.0), 30);
  ASSERT_TRUE(EstimateOf(30).has_value());
  r.z_step_um(4);
  auto no_pose = client.Call(r, 10s);
  ASSERT_FALSE(no_pose.ok());
  EXPECT_NE(no_pose.status().message().find("stage pose"), std::string::npos) << no_pose.status().message();
}

// The whole chain: semvs-stage moves, semvs-imaging renders the sample where
// the stage is, semvs-dfd sweeps, trains and then publishes depth estimates.
TEST(DfdServiceChain, TrainingSweepThroughTheStageGivesDepth) {
  ServiceTest t;
  auto& stage = t.Start("stage");
  auto& imaging = t.Start("imaging", {"--set", "streaming=true", "--set", "pacing=fast"});
  auto& dfd = t.Start("dfd");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("dfd")) << dfd.Log();
  auto estimates = t.participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate,
                                                                      dds::qos::kImageReliable);
  auto model = t.participant().MakeReader<msg::DfdModel>(dds::topics::kDfdModel, dds::qos::kState);
  DfdClient client(t.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest ref;
  ref.kind(msg::DFD_SET_REFERENCE);
  uint64_t ref_id = 0;
  ASSERT_TRUE(client.Call(ref, 10s, &ref_id).ok());
  auto ref_done = client.WaitReply(ref_id, 30s);
  ASSERT_TRUE(ref_done.ok()) << ref_done.status().ToString() << dfd.Log();
  msg::DfdRequest sweep;
  sweep.kind(msg::DFD_TRAIN_SWEEP);
  sweep.z_from_um(-150);
  sweep.z_to_um(0);
  sweep.z_step_um(25);
  uint64_t id = 0;
  auto accepted = client.Call(sweep, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  EXPECT_EQ(accepted->status().code(), msg::REPLY_ACCEPTED);
  auto done = client.WaitReply(id, 150s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << "\n" << dfd.Log();
  EXPECT_EQ(done->status().code(), msg::REPLY_OK) << done->status().message();
  // The trained model is published (transient local: the latest is kept).
  msg::DfdModel m;
  bool trained = false;
  while (!trained && model->WaitTake(&m, 10s)) trained = m.trained();
  ASSERT_TRUE(trained);
  EXPECT_NEAR(m.best_focus_z_um(), 0.0, 25.0);
  // Back at the start pose (in focus): estimates now carry a depth. The
  // median of five frames, as a user would read a noisy per-frame figure.
  msg::SharpnessEstimate e;
  std::vector<double> depths;
  const auto deadline = dds::Clock::now() + 30s;
  while (depths.size() < 5 && dds::Clock::now() < deadline && estimates->WaitTake(&e, 10s))
    if (e.depth_valid()) depths.push_back(e.depth_um());
  ASSERT_EQ(depths.size(), 5u) << dfd.Log();
  std::sort(depths.begin(), depths.end());
  EXPECT_NEAR(depths[2], 0.0, 30.0) << "depths " << depths[0] << " .. " << depths[4] << ", best focus "
                                    << m.best_focus_z_um();
  EXPECT_EQ(dfd.Stop(), 0) << dfd.Log();
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

// The training sweep also learns the optics (issue 15): semvs-dfd is given no
// aperture, the model it publishes carries the aperture and depth of field
// learned from the frames; the test alone reads the scenario to score them.
TEST(DfdServiceChain, TrainingSweepLearnsTheOptics) {
  ServiceTest t;
  auto& stage = t.Start("stage");
  auto& imaging = t.Start("imaging", {"--scenario", "calibration-rig", "--set", "streaming=true", "--set",
                                      "pacing=fast"});
  auto& dfd = t.Start("dfd");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("dfd")) << dfd.Log();
  auto model = t.participant().MakeReader<msg::DfdModel>(dds::topics::kDfdModel, dds::qos::kState);
  DfdClient client(t.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest sweep;
  sweep.kind(msg::DFD_TRAIN_SWEEP);
  sweep.z_from_um(-120);  // the start pose is in focus: the sweep crosses it
  sweep.z_to_um(120);
  sweep.z_step_um(10);
  uint64_t id = 0;
  auto accepted = client.Call(sweep, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  auto done = client.WaitReply(id, 240s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << "\n" << dfd.Log();
  EXPECT_NE(done->status().message().find("aperture"), std::string::npos) << done->status().message();
  std::printf("%s\n", done->status().message().c_str());
  msg::DfdModel m;
  bool learned = false;
  while (!learned && model->WaitTake(&m, 10s)) learned = m.optics_valid();
  ASSERT_TRUE(learned) << done->status().message();
  const sim::Scenario sc = sim::LoadScenario("calibration-rig");
  const sim::Microscope scope(sc);
  EXPECT_NEAR(m.aperture_radius_um(), sc.physics.aperture_radius_um, 0.05 * sc.physics.aperture_radius_um)
      << done->status().message() << " focus " << m.focus_z_um() << "\n" << imaging.Log();
  EXPECT_NEAR(m.depth_of_field_um(), scope.DepthOfFieldUm(sc.column), 0.05 * scope.DepthOfFieldUm(sc.column));
  EXPECT_GT(m.aperture_radius_std_um(), 0);
  EXPECT_NEAR(m.focus_z_um(), 0.0, 0.25 * m.depth_of_field_um());
  EXPECT_NEAR(m.optics_pixel_size_um(), 1.0 / scope.PixelsPerUm(sc.column), 1e-6);
  EXPECT_EQ(dfd.Stop(), 0) << dfd.Log();
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

// A training sweep that cannot learn the optics (a texture-less sample: no
// frame has focus information) says why, and dfd's health turns DEGRADED
// with that reason — not ERROR: it still estimates every frame, and
// a supervisor keeps it as a required service. No optics are published.
TEST(DfdServiceChain, FailedTrainingSweepDegradesTheHealthWithTheReason) {
  ServiceTest t;
  auto& stage = t.Start("stage");
  auto& imaging = t.Start("imaging", {"--scenario", "textureless", "--set", "streaming=true", "--set",
                                      "pacing=fast"});
  auto& dfd = t.Start("dfd");
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("dfd")) << dfd.Log();
  DfdClient client(t.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest sweep;
  sweep.kind(msg::DFD_TRAIN_SWEEP);
  sweep.z_from_um(-60);
  sweep.z_to_um(60);
  sweep.z_step_um(20);
  uint64_t id = 0;
  auto accepted = client.Call(sweep, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  // The final reply (a repeated ACCEPTED is skipped); a REFUSED reply comes back as a kRefused status.
  // The depth model may train or not on noise frames (some pass the texture test); the optics never.
  auto done = client.WaitReply(id, 240s);
  while (done.ok() && done->status().code() == msg::REPLY_ACCEPTED) done = client.WaitReply(id, 240s);
  ASSERT_TRUE(done.ok() || done.status().code() == StatusCode::kRefused) << done.status().ToString() << dfd.Log();
  const std::string why = done.ok() ? done->status().message() : done.status().message();
  EXPECT_TRUE(why.rfind("training failed: ", 0) == 0 || why.rfind("trained: ", 0) == 0) << why;
  EXPECT_NE(why.find("optics not learned: "), std::string::npos) << why;
  // The health says so (wait for the sample that carries it).
  const auto deadline = dds::Clock::now() + 20s;
  dds::ServiceHealth h;
  while (dds::Clock::now() < deadline) {
    h = t.health().Snapshot()["dfd"];
    if (h.last.level() != msg::HEALTH_OK) break;
    t.health().WaitForChange(500ms);
  }
  EXPECT_EQ(h.last.level(), msg::HEALTH_DEGRADED) << h.last.message();
  EXPECT_EQ(h.last.message(), why);
  EXPECT_TRUE(t.health().IsHealthy("dfd"));
  EXPECT_EQ(dfd.Stop(), 0) << dfd.Log();
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

// DFD_DEPTH_MAP end to end: semvs-dfd sweeps semvs-stage, semvs-imaging renders
// where the stage is; the map crosses the wire (transient local: a reader
// created after the reply still gets it), is saved as a float TIFF, and the
// stage is back at the start. The test alone reads the simulator's truth.
TEST(DfdServiceChain, DepthMapSweepPublishesAndSavesTheHeightMap) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("semvs_depth_map_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "height.tiff").string();
  ServiceTest t;
  auto& stage = t.Start("stage");
  auto& imaging = t.Start("imaging", {"--set", "streaming=true", "--set", "pacing=fast"});
  auto& dfd = t.Start("dfd", {"--set", "depth_map_file=" + file});
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("dfd")) << dfd.Log();
  auto stage_state = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  msg::StageState st;
  ASSERT_TRUE(stage_state->WaitTake(&st, 10s));
  const Pose6 start = dds::FromMsg(st.pose());
  // dfd must have seen a frame stamped with the stage pose before it can sweep.
  auto estimates = t.participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate,
                                                                      dds::qos::kImageReliable);
  msg::SharpnessEstimate e;
  ASSERT_TRUE(estimates->WaitTake(&e, 20s)) << dfd.Log();
  DfdClient client(t.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_DEPTH_MAP);
  r.z_from_um(-80);
  r.z_to_um(80);
  r.z_step_um(4);
  uint64_t id = 0;
  auto accepted = client.Call(r, 10s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString() << dfd.Log();
  auto done = client.WaitReply(id, 240s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << "\n" << dfd.Log();
  ASSERT_EQ(done->status().code(), msg::REPLY_OK) << done->status().message();

  auto maps = t.participant().MakeReader<msg::DepthMap>(dds::topics::kDfdDepthMap, dds::qos::kState);
  msg::DepthMap m;
  ASSERT_TRUE(maps->WaitTake(&m, 20s)) << "late joiner got no depth map";
  ASSERT_EQ(m.width(), 512u);
  ASSERT_EQ(m.height(), 512u);
  ASSERT_EQ(m.height_um().size(), 512u * 512u);
  ASSERT_EQ(m.mask().size(), 512u * 512u);
  EXPECT_EQ(m.frames(), 41u);
  EXPECT_GE(m.coverage(), 0.9);
  EXPECT_EQ(m.file(), file);
  EXPECT_NEAR(m.start_z_um(), start.z_um, 0.01);

  // Against the simulator's Z_c at the start pose, mean difference removed.
  const sim::Scenario sc = sim::LoadScenario("thesis-sem-1000x");
  const cv::Mat truth = sim::Microscope(sc).RenderNoiseFree(start, sc.column).depth_um;
  double sum = 0, sum_sq = 0;
  long n = 0;
  for (size_t i = 0; i < m.mask().size(); ++i) {
    if (!m.mask()[i]) {
      EXPECT_TRUE(std::isnan(m.height_um()[i]));
      continue;
    }
    const double zc = m.working_distance_mm() * 1000.0 + m.best_focus_z_um() - m.height_um()[i];
    const double d = zc - truth.at<float>(static_cast<int>(i / 512), static_cast<int>(i % 512));
    sum += d;
    sum_sq += d * d;
    ++n;
  }
  ASSERT_GT(n, 0);
  const double rmse = std::sqrt(sum_sq / n - (sum / n) * (sum / n));
  EXPECT_LT(rmse, 1.5) << "offset " << sum / n;

  // The TIFF: one 32-bit float page, the same values as the topic.
  const cv::Mat tiff = cv::imread(file, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(tiff.empty());
  EXPECT_EQ(tiff.type(), CV_32FC1);
  ASSERT_EQ(tiff.size(), cv::Size(512, 512));
  int differ = 0;
  for (size_t i = 0; i < m.height_um().size(); ++i) {
    const float a = tiff.at<float>(static_cast<int>(i / 512), static_cast<int>(i % 512)), b = m.height_um()[i];
    differ += (std::isnan(a) != std::isnan(b)) || (!std::isnan(a) && a != b);
  }
  EXPECT_EQ(differ, 0);
  EXPECT_TRUE(std::filesystem::exists(dir / "height_confidence.tiff"));

  // The stage is back where the sweep started.
  bool back = false;
  const auto deadline = dds::Clock::now() + 10s;
  while (!back && dds::Clock::now() < deadline && stage_state->WaitTake(&st, 2s))
    back = std::abs(st.pose().z_um() - start.z_um) < 0.01;
  if (!back) back = std::abs(st.pose().z_um() - start.z_um) < 0.01;
  EXPECT_TRUE(back) << "stage z " << st.pose().z_um() << ", started at " << start.z_um;
  EXPECT_EQ(dfd.Stop(), 0) << dfd.Log();
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
  std::filesystem::remove_all(dir);
}

// Teach without truth: dfd measures the height map through the stage, the
// servo (height_map_source=topic) takes it for the desired image of the same view.
TEST(DfdServiceChain, ServoTakesTheMeasuredDepthMap) {
  ServiceTest t;
  auto& stage = t.Start("stage");
  auto& imaging = t.Start("imaging", {"--set", "streaming=true", "--set", "pacing=fast"});
  auto& dfd = t.Start("dfd");
  auto& servo = t.Start("servo", {"--set", "height_map_source=topic"});
  for (const char* s : {"stage", "imaging", "dfd", "servo"}) ASSERT_TRUE(t.WaitHealthy(s)) << s;
  auto estimates = t.participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate,
                                                                      dds::qos::kImageReliable);
  msg::SharpnessEstimate e;
  ASSERT_TRUE(estimates->WaitTake(&e, 20s)) << dfd.Log();
  DfdClient client(t.participant(), dds::topics::kDfdRequest);
  msg::DfdRequest r;
  r.kind(msg::DFD_DEPTH_MAP);
  r.z_from_um(-80);
  r.z_to_um(80);
  r.z_step_um(8);
  uint64_t id = 0;
  ASSERT_TRUE(client.Call(r, 10s, &id).ok()) << dfd.Log();
  auto done = client.WaitReply(id, 240s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << "\n" << dfd.Log();
  ASSERT_EQ(done->status().code(), msg::REPLY_OK) << done->status().message();
  // The desired image: a frame of the view the map was taken of (the stage is
  // back; a reader made now gets no frame scanned during the sweep).
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  msg::Frame f;
  ASSERT_TRUE(frames->WaitTake(&f, 10s));
  ServoClient servo_client(t.participant(), dds::topics::kServoRequest);
  msg::ServoRequest req;
  req.kind(msg::SERVO_SET_DESIRED);
  req.use_frame(true);
  req.desired(f);
  // The map reaches the servo asynchronously (transient local): ask until it is used.
  std::string message;
  const auto deadline = dds::Clock::now() + 20s;
  // (A reply before the map arrived says "planar (no depth map on rt/semvs/dfd/depth_map yet)".)
  const std::string used = "depth: rt/semvs/dfd/depth_map (frame ";
  while (message.find(used) == std::string::npos && dds::Clock::now() < deadline) {
    auto rep = servo_client.Call(req, 10s);
    ASSERT_TRUE(rep.ok()) << rep.status().ToString() << servo.Log();
    message = rep->status().message();
  }
  EXPECT_NE(message.find(used), std::string::npos) << message;
  EXPECT_EQ(servo.Stop(), 0) << servo.Log();
  EXPECT_EQ(dfd.Stop(), 0) << dfd.Log();
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

}  // namespace
}  // namespace semvs::testing
