#include "semvs/common/shm_clean.h"
#include "semvs/common/domain_lock.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>

namespace semvs {
namespace {

namespace fs = std::filesystem;

class ShmClean : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("semvs-shm-test-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Touch(const std::string& name, double age_s) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << "x";
    fs::last_write_time(p, fs::file_time_type::clock::now() -
                               std::chrono::duration_cast<fs::file_time_type::duration>(
                                   std::chrono::duration<double>(age_s)));
    return p;
  }
  bool Exists(const std::string& name) const { return fs::exists(dir_ / name); }
  fs::path dir_;
};

TEST_F(ShmClean, RemovesUnlockedSegmentsAndPortsKeepsLockedAndFreshOnes) {
  Touch("fastrtps_0123456789abcdef", 60);
  Touch("fastrtps_0123456789abcdef_el", 60);  // owner dead: nobody holds the lock
  Touch("fastrtps_port7411", 60);
  Touch("fastrtps_port7411_el", 60);
  Touch("sem.fastrtps_port7411_mutex", 60);
  Touch("fastrtps_port7411_sl", 60);
  Touch("fastrtps_port7412", 60);  // a live port: its _el held, its _sl not
  const fs::path live_port = Touch("fastrtps_port7412_el", 60);
  Touch("fastrtps_port7412_sl", 60);
  const int port_fd = ::open(live_port.c_str(), O_RDWR);
  ASSERT_GE(port_fd, 0);
  ASSERT_EQ(::flock(port_fd, LOCK_SH | LOCK_NB), 0);
  Touch("fastrtps_fedcba9876543210", 60);
  const fs::path live = Touch("fastrtps_fedcba9876543210_el", 60);
  const int fd = ::open(live.c_str(), O_RDWR);  // a live owner holds it
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  Touch("fastrtps_aaaaaaaaaaaaaaaa", 0);
  Touch("fastrtps_aaaaaaaaaaaaaaaa_el", 0);  // just made: its owner may be about to lock it
  Touch("unrelated_file", 60);

  const ShmCleanReport r = CleanStaleFastDdsShm(dir_.string(), 1.0);
  ::close(fd);
  ::close(port_fd);
  EXPECT_FALSE(Exists("fastrtps_port7411_sl"));
  EXPECT_TRUE(Exists("fastrtps_port7412"));
  EXPECT_TRUE(Exists("fastrtps_port7412_el"));
  EXPECT_TRUE(Exists("fastrtps_port7412_sl"));
  EXPECT_FALSE(Exists("fastrtps_0123456789abcdef"));
  EXPECT_FALSE(Exists("fastrtps_0123456789abcdef_el"));
  EXPECT_FALSE(Exists("fastrtps_port7411"));
  EXPECT_FALSE(Exists("fastrtps_port7411_el"));
  EXPECT_FALSE(Exists("sem.fastrtps_port7411_mutex"));
  EXPECT_TRUE(Exists("fastrtps_fedcba9876543210"));
  EXPECT_TRUE(Exists("fastrtps_fedcba9876543210_el"));
  EXPECT_TRUE(Exists("fastrtps_aaaaaaaaaaaaaaaa_el"));
  EXPECT_TRUE(Exists("unrelated_file"));
  EXPECT_EQ(r.removed.size(), 6u);
  EXPECT_EQ(r.in_use, 3);
}

// Data-sharing segments have no lock: a segment no process maps is a dead
// writer's; one this process maps (a live writer or reader) stays, and so
// does a segment too young to be mapped yet.
TEST_F(ShmClean, RemovesDataSharingSegmentsNoProcessMaps) {
  const std::string dead = "fast_datasharing_01.0f.7f.01.05.24.30.f1.01.00.00.00_0.0.1.4";
  const std::string live = "fast_datasharing_01.0f.7f.01.23.48.f4.fb.02.00.00.00_0.0.2.3";
  const std::string fresh = "fast_datasharing_01.0f.7f.01.11.3b.40.35.01.00.00.00_0.0.3.3";
  Touch(dead, 60);
  const fs::path live_path = Touch(live, 60);
  Touch(fresh, 0);
  const int fd = ::open(live_path.c_str(), O_RDONLY);
  ASSERT_GE(fd, 0);
  void* map = ::mmap(nullptr, 1, PROT_READ, MAP_SHARED, fd, 0);
  ASSERT_NE(map, MAP_FAILED);
  ::close(fd);  // the mapping alone keeps it in use
  const ShmCleanReport r = CleanStaleFastDdsShm(dir_.string(), 1.0);
  ::munmap(map, 1);
  EXPECT_FALSE(Exists(dead));
  EXPECT_TRUE(Exists(live));
  EXPECT_TRUE(Exists(fresh));
  EXPECT_EQ(r.removed, std::vector<std::string>{dead});
  EXPECT_EQ(r.in_use, 2);
}

// A dead process's port that a live peer still maps keeps its segment (and
// mutex) but loses its lock files, for Fast DDS to retire when a new owner
// opens it (see shm_clean.h); unmapped, it goes whole, and so does a
// lock-less port nobody maps.
TEST_F(ShmClean, AnUnlockedPortAPeerStillMapsKeepsItsSegmentForFastDdsToRetire) {
  const fs::path mapped = Touch("fastrtps_port7420", 60);
  Touch("fastrtps_port7420_el", 60);
  Touch("fastrtps_port7420_sl", 60);
  Touch("sem.fastrtps_port7420_mutex", 60);
  Touch("fastrtps_port7421", 60);
  Touch("fastrtps_port7421_el", 60);
  Touch("fastrtps_port7422", 60);  // an older cleaner's leftover: no lock file, nobody maps it
  Touch("sem.fastrtps_port7422_mutex", 60);
  const int fd = ::open(mapped.c_str(), O_RDONLY);
  ASSERT_GE(fd, 0);
  void* map = ::mmap(nullptr, 1, PROT_READ, MAP_SHARED, fd, 0);
  ASSERT_NE(map, MAP_FAILED);
  ::close(fd);
  const ShmCleanReport r = CleanStaleFastDdsShm(dir_.string(), 1.0);
  ::munmap(map, 1);
  EXPECT_TRUE(Exists("fastrtps_port7420"));
  EXPECT_TRUE(Exists("sem.fastrtps_port7420_mutex"));
  EXPECT_FALSE(Exists("fastrtps_port7420_el"));
  EXPECT_FALSE(Exists("fastrtps_port7420_sl"));
  EXPECT_FALSE(Exists("fastrtps_port7421"));
  EXPECT_FALSE(Exists("fastrtps_port7421_el"));
  EXPECT_FALSE(Exists("fastrtps_port7422"));
  EXPECT_FALSE(Exists("sem.fastrtps_port7422_mutex"));
  EXPECT_EQ(r.in_use, 0);
}

TEST_F(ShmClean, MissingDirectoryIsNotAnError) {
  const ShmCleanReport r = CleanStaleFastDdsShm((dir_ / "absent").string());
  EXPECT_TRUE(r.removed.empty());
  EXPECT_EQ(r.in_use, 0);
}

}  // namespace
}  // namespace semvs

// ClaimTestDomain (domain_lock.h): a held domain is skipped, a released one
// can be claimed again.
TEST(DomainLock, AHeldDomainIsSkippedAndFreedWhenItsFdCloses) {
  uint32_t a = 209;
  const int fd_a = semvs::ClaimTestDomain(&a);
  ASSERT_GE(fd_a, 0);
  uint32_t b = a;
  const int fd_b = semvs::ClaimTestDomain(&b);
  ASSERT_GE(fd_b, 0);
  EXPECT_NE(b, a);
  EXPECT_GE(b, 10u);
  EXPECT_LE(b, 209u);
  ::close(fd_a);
  uint32_t c = a;
  const int fd_c = semvs::ClaimTestDomain(&c);
  ASSERT_GE(fd_c, 0);
  EXPECT_EQ(c, a);
  ::close(fd_b);
  ::close(fd_c);
}
