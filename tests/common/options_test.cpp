// Options that used to be accepted silently (issue 19) are refused at start,
// with exit code 2 and a message naming the option — real service processes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {

// Starts `service` with `args`, expects exit code 2 and `needle` in its log.
void ExpectRefused(ServiceTest& t, const std::string& service, const std::vector<std::string>& args,
                   const std::string& needle) {
  Process& p = t.Start(service, args);
  EXPECT_EQ(p.Wait(30s), 2) << p.Log();
  EXPECT_NE(p.Log().find(needle), std::string::npos) << "expected '" << needle << "' in:\n" << p.Log();
}

std::string WriteFile(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(path) << text;
  return path.string();
}

TEST(Options, SupervisorRefusesUnknownRequiredServiceAndOverflowingTimeouts) {
  ServiceTest t;
  ExpectRefused(t, "supervisor", {"--set", "required=[stage,nosuch]"}, "unknown service 'nosuch'");
  ExpectRefused(t, "supervisor", {"--set", "frame_timeout_s=1e300"}, "frame_timeout_s must be a duration");
  ExpectRefused(t, "supervisor", {"--set", "move_timeout_s=-1"}, "move_timeout_s must be a duration");
}

TEST(Options, SupervisorRefusesAReportDirItCannotWrite) {
  ServiceTest t;
  ExpectRefused(t, "supervisor", {"--set", "report_dir=/proc/semvs-no-such-dir"}, "report_dir");
  ExpectRefused(t, "supervisor", {"--set", "report_dir=" + std::string(120 * 1024, 'r')}, "characters long");
}

TEST(Options, StageRefusesAConfigThatIsAListOrRepeatsAKey) {
  ServiceTest t;
  ExpectRefused(t, "stage", {"--config", WriteFile("stage-list", "- rate_hz: 100\n- device_id: 1\n")},
                "must be a mapping");
  ExpectRefused(t, "stage", {"--config", WriteFile("stage-dup", "rate_hz: 100\nrate_hz: 50\n")}, "given twice");
}

TEST(Options, EveryServiceRefusesAnUnknownLogLevel) {
  ServiceTest t;
  for (const char* service : {"stage", "supervisor"}) ExpectRefused(t, service, {"--log-level", "bogus"}, "bogus");
}

}  // namespace
}  // namespace semvs::testing
