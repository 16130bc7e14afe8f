#include "report/retention.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace semvs::supervisor {
namespace {

namespace fs = std::filesystem;

class Retention : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("semvs-retention-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void MakeRun(int n, size_t bytes) {
    fs::create_directories(dir_ / ("run-" + std::to_string(n)));
    std::ofstream(dir_ / ("run-" + std::to_string(n)) / "iterations.csv") << std::string(bytes, 'x');
  }
  bool Has(const std::string& name) const { return fs::exists(dir_ / name); }
  fs::path dir_;
};

TEST_F(Retention, NextRunFollowsTheHighestExistingRunNotACounter) {
  EXPECT_EQ(fs::path(NextRunDir(dir_.string())).filename(), "run-1");
  MakeRun(3, 1);
  MakeRun(12, 1);
  std::ofstream(dir_ / "run-99.txt") << "not a run folder";
  EXPECT_EQ(fs::path(NextRunDir(dir_.string())).filename(), "run-13");
}

TEST_F(Retention, KeepsTheNewestRunsWithinCountAndSize) {
  for (int n = 1; n <= 6; ++n) MakeRun(n, 300 * 1024);
  std::ofstream(dir_ / "notes.txt") << "kept";
  ReportRetention r;
  r.keep_runs = 4;
  r.max_total_mb = 100;
  EXPECT_EQ(PruneReports(dir_.string(), r).size(), 2u);
  EXPECT_FALSE(Has("run-1"));
  EXPECT_FALSE(Has("run-2"));
  EXPECT_TRUE(Has("run-3"));
  EXPECT_TRUE(Has("run-6"));
  r.max_total_mb = 0.7;  // 2 runs of 0.29 MB fit, 3 do not
  EXPECT_EQ(PruneReports(dir_.string(), r).size(), 2u);
  EXPECT_FALSE(Has("run-4"));
  EXPECT_TRUE(Has("run-5"));
  EXPECT_TRUE(Has("notes.txt"));
}

TEST_F(Retention, TheNewestRunIsKeptEvenWhenItAloneIsTooLarge) {
  MakeRun(1, 2 * 1024 * 1024);
  MakeRun(2, 2 * 1024 * 1024);
  ReportRetention r;
  r.max_total_mb = 1;
  EXPECT_EQ(PruneReports(dir_.string(), r).size(), 1u);
  EXPECT_TRUE(Has("run-2"));
}

TEST(RetentionOptions, RefusesNonsense) {
  std::string why;
  ReportRetention r;
  EXPECT_TRUE(r.IsValid(&why));
  r.keep_runs = 0;
  EXPECT_FALSE(r.IsValid(&why));
  r = ReportRetention();
  r.max_total_mb = -1;
  EXPECT_FALSE(r.IsValid(&why));
  EXPECT_NE(why.find("report_max_total_mb"), std::string::npos);
}

}  // namespace
}  // namespace semvs::supervisor
