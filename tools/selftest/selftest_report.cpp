#include "selftest_report.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>

namespace semvs::selftest {

const char* ToString(Outcome o) {
  switch (o) {
    case Outcome::kPass: return "pass";
    case Outcome::kFail: return "FAIL";
    case Outcome::kSkip: return "skip";
  }
  return "?";
}

int ExitCode(const std::vector<Check>& checks) {
  if (checks.empty()) return 1;
  bool skipped = false;
  for (const Check& c : checks) {
    if (c.outcome == Outcome::kFail) return 1;
    skipped |= c.outcome == Outcome::kSkip;
  }
  return skipped ? 3 : 0;
}

std::string ToJson(const std::vector<Check>& checks) {
  nlohmann::json j;
  j["exit_code"] = ExitCode(checks);
  j["pass"] = ExitCode(checks) == 0;
  j["checks"] = nlohmann::json::array();
  for (const Check& c : checks)
    j["checks"].push_back({{"name", c.name},
                           {"outcome", c.outcome == Outcome::kFail ? "fail" : ToString(c.outcome)},
                           {"detail", c.detail},
                           {"duration_ms", c.duration_ms}});
  return j.dump(2);
}

std::string ToTable(const std::vector<Check>& checks) {
  size_t w = 5;
  for (const Check& c : checks) w = std::max(w, c.name.size());
  std::string out;
  char buf[512];
  std::snprintf(buf, sizeof buf, "%-*s  %-6s %9s  %s\n", static_cast<int>(w), "check", "result", "ms", "detail");
  out += buf;
  int pass = 0, fail = 0, skip = 0;
  for (const Check& c : checks) {
    std::snprintf(buf, sizeof buf, "%-*s  %-6s %9.1f  %s\n", static_cast<int>(w), c.name.c_str(), ToString(c.outcome),
                  c.duration_ms, c.detail.c_str());
    out += buf;
    pass += c.outcome == Outcome::kPass;
    fail += c.outcome == Outcome::kFail;
    skip += c.outcome == Outcome::kSkip;
  }
  std::snprintf(buf, sizeof buf, "%d passed, %d failed, %d skipped: %s\n", pass, fail, skip,
                ExitCode(checks) == 0 ? "PASS" : (fail ? "FAIL" : "INCOMPLETE"));
  out += buf;
  return out;
}

}  // namespace semvs::selftest
