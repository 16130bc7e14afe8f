#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "selftest_report.h"

namespace semvs::selftest {
namespace {

TEST(SelftestReport, ExitCodeIsFailOverSkipOverPass) {
  EXPECT_EQ(ExitCode({}), 1);  // nothing checked is no pass
  EXPECT_EQ(ExitCode({{"a", Outcome::kPass, "", 1}, {"b", Outcome::kPass, "", 1}}), 0);
  EXPECT_EQ(ExitCode({{"a", Outcome::kPass, "", 1}, {"b", Outcome::kSkip, "", 1}}), 3);
  EXPECT_EQ(ExitCode({{"a", Outcome::kSkip, "", 1}, {"b", Outcome::kFail, "", 1}}), 1);
}

TEST(SelftestReport, JsonAndTableCarryEveryRow) {
  const std::vector<Check> checks = {{"discovery", Outcome::kPass, "3 of 3", 12.5},
                                     {"stage round trip", Outcome::kSkip, "not run: no terminal", 0.5}};
  const auto j = nlohmann::json::parse(ToJson(checks));
  EXPECT_EQ(j["exit_code"], 3);
  EXPECT_FALSE(j["pass"].get<bool>());
  ASSERT_EQ(j["checks"].size(), 2u);
  EXPECT_EQ(j["checks"][1]["outcome"], "skip");
  EXPECT_EQ(j["checks"][0]["duration_ms"], 12.5);
  const std::string t = ToTable(checks);
  EXPECT_NE(t.find("stage round trip  skip"), std::string::npos) << t;
  EXPECT_NE(t.find("1 passed, 0 failed, 1 skipped: INCOMPLETE"), std::string::npos) << t;
}

}  // namespace
}  // namespace semvs::selftest
