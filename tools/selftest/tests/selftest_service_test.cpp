// `semvs selftest` against the simulated rig: semvs-stage, semvs-imaging and
// semvs-calibration as real processes on a private domain; the selftest is a
// real `semvs` process. Its JSON on stdout is what is checked.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <map>

#include "semvs/dds/convert.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/topics.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

// The outcome of each check in the JSON the selftest printed (its stdout is
// the first part of the log: spdlog writes nothing on this path).
std::map<std::string, std::string> Outcomes(const std::string& log, nlohmann::json* out) {
  const size_t b = log.find('{'), e = log.rfind('}');
  if (b == std::string::npos || e == std::string::npos) return {};
  *out = nlohmann::json::parse(log.substr(b, e - b + 1), nullptr, false);
  std::map<std::string, std::string> m;
  if (out->is_discarded()) return m;
  for (const auto& c : (*out)["checks"]) m[c["name"].get<std::string>()] = c["outcome"].get<std::string>();
  return m;
}

std::optional<msg::StageState> LatestState(ServiceTest& t) {
  auto reader = t.participant().MakeReader<msg::StageState>(dds::topics::kStageState, dds::qos::kState);
  msg::StageState s;
  if (!reader->WaitTake(&s, 10s)) return std::nullopt;
  return s;
}

std::string FreshStore(const ServiceTest& t) {
  const std::string path = t.log_dir() + "/calibration.json";
  std::filesystem::remove(path);
  return path;
}

TEST(Selftest, PassesOnTheSimulatedRigAndLeavesTheStageWhereItWas) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  Process& imaging = t.Start("imaging", {"--scenario", "calibration-rig", "--set", "streaming=false"});
  Process& calibration = t.Start("calibration", {"--backend", "sim", "--store", FreshStore(t), "--set", "views=4"});
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("imaging")) << imaging.Log();
  ASSERT_TRUE(t.WaitHealthy("calibration")) << calibration.Log();
  // A calibration on the rig first (the lab's own would come from `semvs calibrate`).
  dds::Client<msg::CalibrationRequest, msg::CalibrationReply> cal(t.participant(), dds::topics::kCalibrationRequest);
  msg::CalibrationRequest req;
  req.model("parallel");
  uint64_t id = 0;
  ASSERT_TRUE(cal.Call(req, 20s, &id).ok()) << calibration.Log();
  auto done = cal.WaitReply(id, 240s);
  ASSERT_TRUE(done.ok() && done->status().code() == msg::REPLY_OK) << calibration.Log();
  const auto before = LatestState(t);
  ASSERT_TRUE(before.has_value());

  Process& selftest = t.StartExecutable("selftest", BinDir() + "/semvs",
                                        {"selftest", "--yes", "--json", "--domain", std::to_string(t.domain()),
                                         "--timeout-s", "30", "--move-um", "25"});
  EXPECT_EQ(selftest.Wait(200s), 0) << selftest.Log();
  nlohmann::json j;
  auto outcomes = Outcomes(selftest.Log(), &j);
  EXPECT_EQ(outcomes["discovery"], "pass") << j.dump(2);
  EXPECT_EQ(outcomes["health stage"], "pass") << j.dump(2);
  EXPECT_EQ(outcomes["health imaging"], "pass") << j.dump(2);
  EXPECT_EQ(outcomes["health calibration"], "pass") << j.dump(2);
  EXPECT_EQ(outcomes["grab"], "pass") << j.dump(2);
  EXPECT_EQ(outcomes["stage round trip"], "pass") << j.dump(2);
  EXPECT_EQ(outcomes["calibration"], "pass") << j.dump(2);
  EXPECT_TRUE(j["pass"].get<bool>());
  // It moved (two more commands) and came back.
  const auto after = LatestState(t);
  ASSERT_TRUE(after.has_value());
  EXPECT_GT(after->last_command_id(), before->last_command_id());
  EXPECT_NEAR(after->pose().x_um(), before->pose().x_um(), 0.05);
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

TEST(Selftest, WithoutATerminalOrYesItDoesNotMoveAndAMissingCalibrationFails) {
  ServiceTest t;
  Process& stage = t.Start("stage");
  Process& calibration = t.Start("calibration", {"--backend", "sim", "--store", FreshStore(t)});
  ASSERT_TRUE(t.WaitHealthy("stage")) << stage.Log();
  ASSERT_TRUE(t.WaitHealthy("calibration")) << calibration.Log();
  const auto before = LatestState(t);
  ASSERT_TRUE(before.has_value());
  // stdin from /dev/null: no terminal to ask on, and no --yes.
  const std::string cmd = "exec '" + BinDir() + "/semvs' selftest --json --services stage,calibration,imaging" +
                          " --timeout-s 3 --domain " + std::to_string(t.domain()) + " < /dev/null";
  Process& selftest = t.StartExecutable("selftest", "/bin/sh", {"-c", cmd});
  EXPECT_EQ(selftest.Wait(120s), 1) << selftest.Log();
  nlohmann::json j;
  auto outcomes = Outcomes(selftest.Log(), &j);
  EXPECT_EQ(outcomes["stage round trip"], "skip") << j.dump(2);
  EXPECT_EQ(outcomes["calibration"], "fail") << j.dump(2);
  EXPECT_EQ(outcomes["health imaging"], "fail") << j.dump(2);  // not started
  EXPECT_EQ(outcomes["discovery"], "fail") << j.dump(2);
  EXPECT_EQ(outcomes["health stage"], "pass") << j.dump(2);
  bool said_why = false;
  for (const auto& c : j["checks"])
    if (c["name"] == "stage round trip") said_why = c["detail"].get<std::string>().find("--yes") != std::string::npos;
  EXPECT_TRUE(said_why) << j.dump(2);
  const auto after = LatestState(t);
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->last_command_id(), before->last_command_id());  // nothing was commanded
  EXPECT_DOUBLE_EQ(after->pose().x_um(), before->pose().x_um());
  EXPECT_EQ(stage.Stop(), 0) << stage.Log();
}

}  // namespace
}  // namespace semvs::testing
