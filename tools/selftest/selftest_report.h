#pragma once
// The result of `semvs selftest`: one row per check, printed as a table or
// JSON, and the exit code. DDS-free (the checks live in cli_selftest.cpp).
#include <string>
#include <vector>

namespace semvs::selftest {

enum class Outcome { kPass, kFail, kSkip };
const char* ToString(Outcome o);

struct Check {
  std::string name;    // "discovery", "health stage", "grab", "stage round trip", "calibration"
  Outcome outcome = Outcome::kFail;
  std::string detail;  // what was seen, or why it failed / was skipped
  double duration_ms = 0;
};

// Exit codes: 0 every check passed; 1 a check failed; 3 none failed but one
// was skipped (e.g. the stage round trip without --yes and without a terminal).
int ExitCode(const std::vector<Check>& checks);
// {"pass": bool, "exit_code": n, "checks": [{"name", "outcome", "detail", "duration_ms"}]}
std::string ToJson(const std::vector<Check>& checks);
// A fixed-width table: check | result | ms | detail, then a summary line.
std::string ToTable(const std::vector<Check>& checks);

}  // namespace semvs::selftest
