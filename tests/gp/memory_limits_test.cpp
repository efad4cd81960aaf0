// Issue 25 item 12: the memory a run may use counts MemAvailable, the
// process's cgroup (v2 memory.max, v1 memory.limit_in_bytes) and RLIMIT_AS,
// whichever leaves least; a refusal advises only what the run can take.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "base/error.h"
#include "gp/train_estimate.h"

namespace posemap::gp {
namespace {

namespace fs = std::filesystem;
constexpr std::uint64_t GiB = std::uint64_t{1} << 30;

class MemoryLimits : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("posemap_memory_limits_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "proc" / "self");
    put("proc/meminfo", "MemTotal: 67108864 kB\nMemAvailable: 33554432 kB\n");  // 32 GiB
  }
  void TearDown() override { fs::remove_all(root_); }
  void put(const std::string& rel, const std::string& text) {
    fs::create_directories((root_ / rel).parent_path());
    write_file_atomic(root_ / rel, text);
  }
  std::uint64_t available(std::uint64_t as_limit = 0, std::uint64_t as_used = 0) {
    return available_memory_bytes(root_.string() + "/", as_limit, as_used);
  }
  fs::path root_;
};

TEST_F(MemoryLimits, MemAvailableAloneWhenNothingLimitsMore) {
  put("proc/self/cgroup", "0::/\n");
  put("sys/fs/cgroup/memory.max", "max\n");
  EXPECT_EQ(available(), 32 * GiB);
}

TEST_F(MemoryLimits, TheProcessOwnCgroupV2LimitCounts) {
  put("proc/self/cgroup", "0::/user.slice/job.scope\n");
  put("sys/fs/cgroup/user.slice/job.scope/memory.max", std::to_string(2 * GiB) + "\n");
  put("sys/fs/cgroup/user.slice/job.scope/memory.current", std::to_string(GiB / 2) + "\n");
  EXPECT_EQ(available(), 2 * GiB - GiB / 2);
}

TEST_F(MemoryLimits, ACgroupV1LimitCounts) {
  put("proc/self/cgroup", "5:cpu,cpuacct:/x\n4:memory:/docker/abc\n");
  put("sys/fs/cgroup/memory/docker/abc/memory.limit_in_bytes", std::to_string(3 * GiB) + "\n");
  put("sys/fs/cgroup/memory/docker/abc/memory.usage_in_bytes", std::to_string(GiB) + "\n");
  EXPECT_EQ(available(), 2 * GiB);
  // v1's "no limit" (a page-rounded 2^63) is no limit.
  put("sys/fs/cgroup/memory/docker/abc/memory.limit_in_bytes", "9223372036854771712\n");
  EXPECT_EQ(available(), 32 * GiB);
}

TEST_F(MemoryLimits, RlimitAsCountsBeyondWhatIsMappedAlready) {
  EXPECT_EQ(available(4 * GiB, GiB), 3 * GiB);
  EXPECT_GT(available(4 * GiB, 5 * GiB), 0u);  // over already: almost nothing, still "known"
  EXPECT_LT(available(4 * GiB, 5 * GiB), GiB);
}

TEST_F(MemoryLimits, ARefusalAdvisesOnlyWhatTheRunCanTake) {
  const TrainEstimate e = estimate_training(ModelKind::Dense, 20000, 60, 2, 200, 10, 1);
  auto message = [&](FitAdvice advice) {
    try {
      check_fits(e, GiB, 2, advice);
    } catch (const Error& err) {
      return std::string(err.what());
    }
    return std::string();
  };
  const std::string plain = message({});
  EXPECT_NE(plain.find("--model sparse"), std::string::npos) << plain;
  EXPECT_NE(plain.find("--every"), std::string::npos) << plain;
  const std::string matrix = message({.every = false, .sparse = true});
  EXPECT_EQ(matrix.find("--every"), std::string::npos) << matrix;
  const std::string dynamics = message({.every = true, .sparse = false});
  EXPECT_EQ(dynamics.find("--model sparse"), std::string::npos) << dynamics;
  EXPECT_NE(dynamics.find("--every"), std::string::npos) << dynamics;
}

}  // namespace
}  // namespace posemap::gp
