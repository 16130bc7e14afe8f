// semvs-servo with height_map_source=topic: the desired view's depth comes
// from rt/semvs/dfd/depth_map (the dfd service's DFD_DEPTH_MAP). A real servo
// process; the test publishes the map (transient local) and desired frames.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <optional>
#include <string>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs {
namespace {

using namespace std::chrono_literals;
using ServoClient = dds::Client<msg::ServoRequest, msg::ServoReply>;

constexpr int kSize = 128;

Frame Texture(uint64_t seq, int size = kSize) {
  cv::Mat big(size, size, CV_32F);
  cv::RNG rng(42);
  rng.fill(big, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(big, big, cv::Size(0, 0), 2.0);
  cv::normalize(big, big, 40, 215, cv::NORM_MINMAX);
  Frame f;
  big.convertTo(f.image, CV_8U);
  f.seq = seq;
  f.pixel_size_um = 0.5;
  f.magnification = 1000;
  f.working_distance_mm = 10;
  return f;
}

// A map of `size`² pixels, height = a tilt of 0.02 µm/px, the first `measured` pixels measured.
msg::DepthMap Map(uint64_t frame_seq, int size, size_t measured) {
  msg::DepthMap m;
  m.frame_seq(frame_seq);
  m.width(size);
  m.height(size);
  const size_t n = size_t(size) * size;
  m.height_um().resize(n);
  m.confidence().assign(n, 0.5f);
  m.mask().assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    m.height_um()[i] = i < measured ? 0.02f * float(i % size) : std::numeric_limits<float>::quiet_NaN();
    if (i < measured) m.mask()[i] = 255;
  }
  m.best_focus_z_um(1.5);
  m.working_distance_mm(10);
  m.pixel_size_um(0.5);
  m.coverage(double(measured) / n);
  m.frames(41);
  m.function("tenengrad");
  return m;
}

class ServoDepthMapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    proc_ = &t_.Start("servo", {"--set", "dof_mask=35", "--set", "height_map_source=topic"});
    ASSERT_TRUE(t_.WaitHealthy("servo")) << proc_->Log();
    client_ = std::make_unique<ServoClient>(t_.participant(), dds::topics::kServoRequest);
    maps_ = t_.participant().MakeWriter<msg::DepthMap>(dds::topics::kDfdDepthMap, dds::qos::kState);
    ASSERT_TRUE(maps_->WaitForMatch(1, 10s)) << "the servo does not read the depth-map topic";
  }
  void TearDown() override { EXPECT_EQ(proc_->Stop(), 0) << proc_->Log(); }

  // SET_DESIRED from a frame, repeated until the reply satisfies `done` (the
  // map is asynchronous to the request) or 10 s pass; the last reply or status.
  Result<msg::ServoReply> SetDesiredUntil(const std::function<bool(const Result<msg::ServoReply>&)>& done,
                                          int size = kSize) {
    msg::ServoRequest req;
    req.kind(msg::SERVO_SET_DESIRED);
    req.use_frame(true);
    req.desired(dds::ToMsg(Texture(1, size)));
    const auto deadline = dds::Clock::now() + 10s;
    while (true) {
      auto rep = client_->Call(req, 10s);
      if (done(rep) || dds::Clock::now() > deadline) return rep;
    }
  }

  testing::ServiceTest t_;
  Process* proc_ = nullptr;
  std::unique_ptr<ServoClient> client_;
  std::unique_ptr<dds::Writer<msg::DepthMap>> maps_;
};

TEST_F(ServoDepthMapTest, DesiredImageTakesTheMapFromTheTopic) {
  // Before any map: planar, and the reply says so.
  auto before = SetDesiredUntil([](const auto&) { return true; });
  ASSERT_TRUE(before.ok()) << before.status().ToString();
  EXPECT_NE(before->status().message().find("planar"), std::string::npos) << before->status().message();
  ASSERT_TRUE(maps_->Write(Map(77, kSize, size_t(kSize) * kSize)));
  auto after = SetDesiredUntil([](const auto& r) {
    return r.ok() && r->status().message().find("depth_map (frame 77") != std::string::npos;
  });
  ASSERT_TRUE(after.ok()) << after.status().ToString();
  EXPECT_NE(after->status().message().find("depth_map (frame 77, coverage 1)"), std::string::npos)
      << after->status().message();
}

TEST_F(ServoDepthMapTest, OnlyMeasuredPixelsAreUsed) {
  // 40 measured pixels: fewer than the servo's minimum once the mask applies.
  ASSERT_TRUE(maps_->Write(Map(5, kSize, 40)));
  auto rep = SetDesiredUntil([](const auto& r) { return !r.ok(); });
  ASSERT_FALSE(rep.ok());
  EXPECT_NE(rep.status().message().find("usable pixels after border and mask"), std::string::npos)
      << rep.status().ToString();
}

TEST_F(ServoDepthMapTest, MapOfAnotherSizeIsRefused) {
  ASSERT_TRUE(maps_->Write(Map(9, 64, 64 * 64)));
  auto rep = SetDesiredUntil([](const auto& r) { return !r.ok(); });
  ASSERT_FALSE(rep.ok());
  EXPECT_NE(rep.status().message().find("depth map from the topic is 64x64"), std::string::npos)
      << rep.status().ToString();
}

}  // namespace
}  // namespace semvs
