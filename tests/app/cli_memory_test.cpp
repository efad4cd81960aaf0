// Issue 25 item 12: memory estimates before the allocations that depend on
// input.  train --matrix is read in blocks and refused from its first rows
// and its size (a 40 MB text matrix once took 1.4 GB before the refusal);
// RLIMIT_AS (ulimit -v) counts as a limit, so a limited run is refused with
// the estimate instead of ending in std::bad_alloc.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "base/atomic_file.h"
#include "cli_runner.h"
#include "test_support.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;
using namespace testing;

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

struct Measured {
  int code = -1;
  long peak_kib = 0;  // the child's peak resident set (ru_maxrss)
  std::string output;
};

// posemap ARGS with RLIMIT_AS at `as_limit` bytes (0: as it is), stdout and
// stderr into `log`; its exit status and peak memory from wait4.
Measured run_measured(const std::vector<std::string>& args, const fs::path& log, rlim_t as_limit = 0) {
  pid_t pid = ::fork();
  if (pid == 0) {
    if (as_limit > 0) {
      struct rlimit rl{as_limit, as_limit};
      ::setrlimit(RLIMIT_AS, &rl);
    }
    int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::string bin = posemap_binary().string();
    std::vector<std::string> copy = args;
    std::vector<char*> argv{bin.data()};
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  Measured r;
  int status = 0;
  struct rusage ru{};
  ::wait4(pid, &status, 0, &ru);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.peak_kib = ru.ru_maxrss;
  r.output = read_file(log);
  return r;
}

class CliMemory : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("posemap_cli_memory_{}", ::getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // `rows` × `cols` numbers as text, 9 bytes each ("0.123000 ").
  fs::path matrix(const std::string& name, int rows, int cols) {
    std::string text;
    text.reserve(static_cast<size_t>(rows) * cols * 11);
    for (int i = 0; i < rows; ++i) {
      for (int c = 0; c < cols; ++c) text += fmt::format("{:.6f}{}", 0.001 * ((i * 31 + c * 17) % 997), c + 1 < cols ? ' ' : '\n');
    }
    write_file_atomic(dir_ / name, text);
    return dir_ / name;
  }
  fs::path dir_;
};

TEST_F(CliMemory, AHugeMatrixIsRefusedFromItsFirstRowsWithoutReadingItWhole) {
  // 40,000 rows × 100 (about 36 MB of text): a dense GP on it needs about
  // 115 GB, refused on any machine.
  const fs::path m = matrix("big.txt", 40000, 100);
  const std::uintmax_t bytes = fs::file_size(m);
  ASSERT_GT(bytes, 30u << 20);
  const Measured base = run_measured({"--version"}, dir_ / "version.log");
  const Measured r = run_measured({"train", "--matrix", m.string(), "--model", "dense", "-o", (dir_ / "x.json").string()},
                             dir_ / "train.log");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_TRUE(has(r.output, "needs about")) << r.output;
  EXPECT_FALSE(has(r.output, "--every")) << "a matrix takes no --every:\n" << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "x.json"));
  // Refused before the text was held: the peak is the program's own, not
  // the file's 36 MB (or the 1.4 GB the whole-file reader once took).
  EXPECT_LT(r.peak_kib - base.peak_kib, static_cast<long>(bytes / 1024 / 4))
      << "peak " << r.peak_kib << " KiB against " << base.peak_kib << " KiB for --version; the file is "
      << bytes / 1024 << " KiB";
}

TEST_F(CliMemory, UlimitVCountsAsALimitAndIsNamed) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // The sanitizers reserve terabytes of shadow address space at start-up: no
  // program of theirs starts under a 1.5 GB RLIMIT_AS.
  GTEST_SKIP() << "an address-space limit cannot be tested under the sanitizers";
#endif
  // 6,000 rows: a dense GP needs about 2.6 GB, over a 1.5 GB address space.
  const fs::path m = matrix("mid.txt", 6000, 3);
  const Measured r = run_measured({"train", "--matrix", m.string(), "--model", "dense", "--iterations", "1", "-o",
                              (dir_ / "x.json").string()},
                             dir_ / "train.log", rlim_t{1500} << 20);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_TRUE(has(r.output, "needs about")) << r.output;
  EXPECT_TRUE(has(r.output, "ulimit -v")) << r.output;
  EXPECT_FALSE(has(r.output, "internal error")) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "x.json"));
}

}  // namespace
}  // namespace posemap
