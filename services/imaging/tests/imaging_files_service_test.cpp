// Service-level tests of `semvs-imaging --backend files` on real images Debian
// ships (visp-images-data): a real process on a private domain; every wait is
// on a reply or a sample with a timeout.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>
#include <opencv2/imgcodecs.hpp>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {
namespace fs = std::filesystem;
using GrabClient = dds::Client<msg::GrabRequest, msg::ColumnReply>;
using CommandClient = dds::Client<msg::ColumnCommand, msg::ColumnReply>;

const std::string kBlur = "/usr/share/visp-images-data/ViSP-images/Gaussian-filter/Klimt_gray_Gaussian_blur_sigma=";

// A focus series recording: four blur levels with a WD each.
std::string FocusSeries(const std::string& extra_row = "") {
  const fs::path dir = fs::temp_directory_path() /
                       ("semvs-files-" + std::to_string(getpid()) + "-" +
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "frames.csv") << "file,wd_mm,magnification\n"
                                    << kBlur << "7.0.png,9.3,500\n"
                                    << kBlur << "2.0.png,9.8,500\n"
                                    << kBlur << "0.5.png,10.0,500\n"
                                    << kBlur << "5.0.png,10.5,500\n"
                                    << extra_row;
  return dir.string();
}

bool Same(const msg::Frame& m, const std::string& file) {
  const Result<Frame> f = dds::FromMsg(m);
  cv::Mat ref = cv::imread(file, cv::IMREAD_GRAYSCALE);
  return f.ok() && !ref.empty() && f->image.size() == ref.size() && cv::norm(f->image, ref, cv::NORM_INF) == 0;
}

std::optional<msg::Frame> GrabOne(ServiceTest& t, GrabClient& grab, dds::Reader<msg::Frame>& frames) {
  msg::GrabRequest req;
  req.count(1);
  uint64_t id = 0;
  if (!grab.Call(req, 10s, &id).ok() || !grab.WaitReply(id, 10s).ok()) return std::nullopt;
  msg::Frame f;
  while (frames.WaitTake(&f, 10s))
    if (f.request_id() == id) return f;
  return std::nullopt;
}

TEST(ImagingFiles, ServesTheRecordingInSidecarOrderWithItsMetadata) {
  ServiceTest t;
  const std::string dir = FocusSeries();
  auto& imaging = t.Start("imaging", {"--backend", "files", "--files", dir, "--set", "follow_stage=false"});
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  auto states = t.participant().MakeReader<msg::ColumnState>(dds::topics::kImagingState, dds::qos::kState);
  msg::ColumnState s;
  ASSERT_TRUE(states->WaitTake(&s, 10s));
  EXPECT_EQ(s.backend(), "files");
  EXPECT_DOUBLE_EQ(s.magnification(), 500);
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  const char* order[] = {"7.0", "2.0", "0.5", "5.0", "7.0"};
  const double wd[] = {9.3, 9.8, 10.0, 10.5, 9.3};
  for (int i = 0; i < 5; ++i) {
    const std::optional<msg::Frame> f = GrabOne(t, grab, *frames);
    ASSERT_TRUE(f.has_value()) << imaging.Log();
    EXPECT_TRUE(Same(*f, kBlur + order[i] + ".png")) << "grab " << i;
    EXPECT_DOUBLE_EQ(f->working_distance_mm(), wd[i]);
    EXPECT_EQ(f->width(), s.width());
  }
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  fs::remove_all(dir);
}

TEST(ImagingFiles, NearestWorkingDistanceFollowsTheColumnCommand) {
  ServiceTest t;
  const std::string dir = FocusSeries();
  auto& imaging = t.Start("imaging", {"--backend", "files", "--files", dir, "--set", "files.order=nearest_wd"});
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  CommandClient column(t.participant(), dds::topics::kImagingCommand);
  for (auto [wd_mm, sigma] : std::vector<std::pair<double, std::string>>{{10.45, "5.0"}, {9.75, "2.0"}, {10.01, "0.5"}}) {
    msg::ColumnCommand cmd;
    cmd.kind(msg::COLUMN_SET_WORKING_DISTANCE);
    cmd.value(wd_mm);
    ASSERT_TRUE(column.Call(cmd, 10s).ok()) << imaging.Log();
    const std::optional<msg::Frame> f = GrabOne(t, grab, *frames);
    ASSERT_TRUE(f.has_value()) << imaging.Log();
    EXPECT_TRUE(Same(*f, kBlur + sigma + ".png")) << "WD " << wd_mm;
  }
  msg::ColumnCommand mag;
  mag.kind(msg::COLUMN_SET_MAGNIFICATION);
  mag.value(2000);
  const Result<msg::ColumnReply> refused = column.Call(mag, 10s);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kRefused);
  EXPECT_EQ(imaging.Stop(), 0) << imaging.Log();
  fs::remove_all(dir);
}

TEST(ImagingFiles, ABadSidecarIsRefusedAtStartWithItsLine) {
  ServiceTest t;
  const std::string dir = FocusSeries(kBlur + "0.5.png,ten,500\n");
  auto& imaging = t.Start("imaging", {"--backend", "files", "--files", dir});
  EXPECT_EQ(imaging.Wait(20s), 2) << imaging.Log();
  EXPECT_NE(imaging.Log().find("frames.csv:6, column wd_mm: 'ten' is not a number"), std::string::npos) << imaging.Log();
  fs::remove_all(dir);
}

// deploy/lab-sem-recorded.yaml as `semvs up` runs it (from the repository
// root, the test's working directory): the recorded focus series is served
// and dfd estimates its frames.
TEST(ImagingFiles, LabSemRecordedDeploymentServesTheExampleRecording) {
  ServiceTest t;
  Process& up = t.StartExecutable("up", BinDir() + "/semvs",
                                  {"up", "--deployment", "deploy/lab-sem-recorded.yaml", "--only", "stage,imaging,dfd",
                                   "--domain", std::to_string(t.domain()), "--log-dir", t.log_dir() + "/up"});
  ASSERT_TRUE(t.WaitHealthy("imaging", 60s)) << up.Log();
  ASSERT_TRUE(t.WaitHealthy("dfd", 60s)) << up.Log();
  // `semvs up` itself says when it saw all three healthy (polling its log, the only signal it gives).
  const auto deadline = dds::Clock::now() + 60s;
  while (up.Log().find("all 3 service(s) healthy") == std::string::npos && dds::Clock::now() < deadline)
    std::this_thread::sleep_for(50ms);
  ASSERT_NE(up.Log().find("all 3 service(s) healthy"), std::string::npos) << up.Log();
  auto frames = t.participant().MakeReader<msg::Frame>(dds::topics::kImagingFrame, dds::qos::kImageReliable);
  auto estimates = t.participant().MakeReader<msg::SharpnessEstimate>(dds::topics::kDfdEstimate, dds::qos::kImageReliable);
  ASSERT_TRUE(frames->WaitForMatch(1, 10s));
  ASSERT_TRUE(estimates->WaitForMatch(1, 10s));
  CommandClient column(t.participant(), dds::topics::kImagingCommand);
  msg::ColumnCommand cmd;
  cmd.kind(msg::COLUMN_SET_WORKING_DISTANCE);
  cmd.value(10.0);  // the sharpest frame of the series
  ASSERT_TRUE(column.Call(cmd, 10s).ok());
  GrabClient grab(t.participant(), dds::topics::kImagingGrab);
  const std::optional<msg::Frame> f = GrabOne(t, grab, *frames);
  ASSERT_TRUE(f.has_value()) << up.Log();
  EXPECT_TRUE(Same(*f, kBlur + "0.5.png"));
  msg::SharpnessEstimate e;
  bool seen = false;
  while (!seen && estimates->WaitTake(&e, 10s)) seen = e.frame_seq() == f->header().seq();
  EXPECT_TRUE(seen) << "dfd estimated the recorded frame";
  EXPECT_EQ(up.Stop(), 0) << up.Log();
}

}  // namespace
}  // namespace semvs::testing
