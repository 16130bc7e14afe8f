// Service-level tests of semvs-calibration: real processes on a private
// domain; waits are on replies and samples with timeouts, never sleeps.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "Calibration.h"
#include "CalibrationPubSubTypes.h"
#include "Imaging.h"
#include "ImagingPubSubTypes.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace {

using namespace std::chrono_literals;
using semvs::dds::Client;
using semvs::msg::CalibrationReply;
using semvs::msg::CalibrationRequest;
using semvs::msg::CalibrationResult;

std::string FreshStore(const semvs::testing::ServiceTest& t) {
  const std::string path = t.log_dir() + "/calibration.json";
  std::filesystem::remove(path);
  return path;
}

// The result as a late-joining subscriber sees it (transient local).
bool LateJoinerResult(semvs::testing::ServiceTest& t, CalibrationResult* out, std::chrono::milliseconds timeout) {
  auto reader = t.participant().MakeReader<CalibrationResult>(semvs::dds::topics::kCalibrationResult,
                                                             semvs::dds::qos::kState);
  return reader->WaitTake(out, timeout);
}

TEST(CalibrationService, SimResultPublishedKeptForLateJoinerAndAfterRestart) {
  semvs::testing::ServiceTest t;
  const std::string store = FreshStore(t);
  const std::vector<std::string> args = {"--backend", "sim", "--store", store, "--set", "views=4"};
  auto& svc = t.Start("calibration", args);
  ASSERT_TRUE(t.WaitHealthy("calibration")) << svc.Log();

  Client<CalibrationRequest, CalibrationReply> client(t.participant(), semvs::dds::topics::kCalibrationRequest);
  CalibrationRequest req;
  req.model("parallel");
  uint64_t id = 0;
  auto accepted = client.Call(req, 20s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString() << svc.Log();
  EXPECT_EQ(accepted->status().code(), semvs::msg::REPLY_ACCEPTED) << accepted->status().message();
  auto done = client.WaitReply(id, 180s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << svc.Log();
  ASSERT_EQ(done->status().code(), semvs::msg::REPLY_OK) << done->status().message();
  const double truth = 0.00897 * 1000 * 512 / 1024.0;  // p = k·M at 512 px (calibration-rig)
  EXPECT_NEAR(done->result().px(), truth, 1e-3 * truth);
  EXPECT_NEAR(done->result().py(), truth, 1e-3 * truth);
  EXPECT_TRUE(done->result().valid());
  EXPECT_EQ(done->result().view_rms_px().size(), 4u);
  EXPECT_EQ(done->result().covariance().size(), 4u);  // px, py

  CalibrationResult late;
  ASSERT_TRUE(LateJoinerResult(t, &late, 10s));
  EXPECT_DOUBLE_EQ(late.px(), done->result().px());
  EXPECT_TRUE(std::filesystem::exists(store));

  // Restart: the stored result is published again.
  EXPECT_EQ(svc.Stop(), 0) << svc.Log();
  auto& again = t.Start("calibration", args);
  ASSERT_TRUE(t.WaitHealthy("calibration")) << again.Log();
  CalibrationResult after;
  ASSERT_TRUE(LateJoinerResult(t, &after, 10s)) << again.Log();
  EXPECT_DOUBLE_EQ(after.px(), done->result().px());
  EXPECT_DOUBLE_EQ(after.rms_px(), done->result().rms_px());
  EXPECT_EQ(again.Stop(), 0) << again.Log();
}

TEST(CalibrationService, PatternNotFoundIsAnErrorAndNothingIsPublished) {
  semvs::testing::ServiceTest t;
  auto& svc = t.Start("calibration", {"--backend", "sim", "--store", FreshStore(t)});
  ASSERT_TRUE(t.WaitHealthy("calibration")) << svc.Log();
  Client<CalibrationRequest, CalibrationReply> client(t.participant(), semvs::dds::topics::kCalibrationRequest);
  CalibrationRequest req;
  req.images_dir(SEMVS_CALIBRATION_TEST_DATA "/blank");
  req.pattern("chessboard:9x7:10");
  uint64_t id = 0;
  auto accepted = client.Call(req, 20s, &id);
  ASSERT_TRUE(accepted.ok()) << accepted.status().ToString();
  auto done = client.WaitReply(id, 60s);
  ASSERT_FALSE(done.ok());  // the client turns REFUSED / ERROR replies into a failed Result
  EXPECT_EQ(done.status().code(), semvs::StatusCode::kRefused) << done.status().ToString();
  EXPECT_NE(done.status().message().find("too few views"), std::string::npos) << done.status().message();
  EXPECT_NE(done.status().message().find("pattern not found"), std::string::npos) << done.status().message();
  CalibrationResult none;
  EXPECT_FALSE(LateJoinerResult(t, &none, 1500ms));  // bounded wait for an absence
  EXPECT_EQ(svc.Stop(), 0) << svc.Log();
}

TEST(CalibrationService, BadRequestRefusedAtOnce) {
  semvs::testing::ServiceTest t;
  auto& svc = t.Start("calibration", {"--backend", "sim", "--store", FreshStore(t)});
  ASSERT_TRUE(t.WaitHealthy("calibration")) << svc.Log();
  Client<CalibrationRequest, CalibrationReply> client(t.participant(), semvs::dds::topics::kCalibrationRequest);
  CalibrationRequest req;
  req.model("orthographic");
  auto r = client.Call(req, 20s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), semvs::StatusCode::kRefused) << r.status().ToString();
  EXPECT_NE(r.status().message().find("orthographic"), std::string::npos);
  req.model("parallel");
  req.images_dir("/nonexistent/dir");
  req.pattern("chessboard:9x7:10");
  r = client.Call(req, 20s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), semvs::StatusCode::kRefused) << r.status().ToString();
  EXPECT_NE(r.status().message().find("not a directory"), std::string::npos);
  req.images_dir("");
  req.pattern("");
  req.views(2);
  r = client.Call(req, 20s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("views"), std::string::npos);
  EXPECT_EQ(svc.Stop(), 0) << svc.Log();
}

TEST(CalibrationService, BadConfigRefusedWithUsageExit) {
  semvs::testing::ServiceTest t;
  auto& svc = t.Start("calibration", {"--set", "views=1"});
  EXPECT_EQ(svc.Wait(20s), 2) << svc.Log();
}

// Through the stage and imaging services (sim backends): the pose set is sent
// on the stage topics and frames are grabbed from imaging.
// Skipped when semvs-stage / semvs-imaging are not built.
TEST(CalibrationService, DrivesStageAndImagingThroughTopics) {
  const std::string bin = semvs::testing::BinDir();
  if (!std::filesystem::exists(bin + "/semvs-stage") || !std::filesystem::exists(bin + "/semvs-imaging"))
    GTEST_SKIP() << "semvs-stage / semvs-imaging not built";
  semvs::testing::ServiceTest t;
  auto& stage = t.Start("stage");
  auto& imaging = t.Start("imaging", {"--scenario", "calibration-rig", "--set", "streaming=false"});
  auto& svc = t.Start("calibration", {"--backend", "topics", "--store", FreshStore(t), "--set", "views=4"});
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("calibration")) << svc.Log();
  {
    Client<semvs::msg::GrabRequest, semvs::msg::ColumnReply> grab(t.participant(), semvs::dds::topics::kImagingGrab);
    semvs::msg::GrabRequest g;
    g.count(1);
    auto r = grab.Call(g, 20s);
    ASSERT_TRUE(r.ok()) << "imaging answers grabs: " << r.status().ToString() << imaging.Log();
  }
  Client<CalibrationRequest, CalibrationReply> client(t.participant(), semvs::dds::topics::kCalibrationRequest);
  CalibrationRequest req;
  uint64_t id = 0;
  ASSERT_TRUE(client.Call(req, 20s, &id).ok());
  auto done = client.WaitReply(id, 240s);
  ASSERT_TRUE(done.ok()) << done.status().ToString() << svc.Log();
  ASSERT_EQ(done->status().code(), semvs::msg::REPLY_OK) << done->status().message() << svc.Log();
  const double truth = 0.00897 * 1000 * 512 / 1024.0;
  EXPECT_NEAR(done->result().px(), truth, 1e-3 * truth);
  EXPECT_NEAR(done->result().magnification(), 1000, 1e-9);
  CalibrationResult late;
  ASSERT_TRUE(LateJoinerResult(t, &late, 10s));
  EXPECT_DOUBLE_EQ(late.px(), done->result().px());
  EXPECT_EQ(svc.Stop(), 0) << svc.Log();
}

}  // namespace
