// Issue 25 items 9 and 14: a set of outputs replaces its folder in one swap,
// even beside other files (a SIGKILL at any step leaves the old set or the
// new one, never a mix); a failed run removes the parent folders it made;
// temporaries a SIGKILL left behind are swept by the next write.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <map>
#include <string>

#include "base/atomic_file.h"
#include "base/error.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;

class OutputFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("posemap_output_folder_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    OutputFolder::set_fault_hook({});
    fs::remove_all(dir_);
  }
  // Every entry of `d` (hidden ones too) and its content.
  static std::map<std::string, std::string> contents(const fs::path& d) {
    std::map<std::string, std::string> out;
    for (const auto& e : fs::directory_iterator(d)) out[e.path().filename().string()] = read_file(e.path());
    return out;
  }
  // Writes the set {a.png, maps.json} with `tag` into `dest`, killed by
  // SIGKILL at `kill_at` (a fault step) in a child process.
  static void write_set_killed(const fs::path& dest, const std::string& tag, const std::string& kill_at) {
    pid_t pid = ::fork();
    if (pid == 0) {
      OutputFolder::set_fault_hook([kill_at](const char* step) {
        if (kill_at == step) ::raise(SIGKILL);
      });
      try {
        OutputFolder f(dest);
        write_file_atomic(f.file("a.png"), "a " + tag);
        write_file_atomic(f.file("maps.json"), "m " + tag);
        f.commit();
      } catch (...) {
        ::_exit(3);
      }
      ::_exit(0);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the child was not killed at " << kill_at;
  }
  fs::path dir_;
};

TEST_F(OutputFolderTest, KilledAtEveryStepBesideOtherFilesLeavesOneWholeSet) {
  const fs::path dest = dir_ / "out";
  fs::create_directories(dest);
  write_file_atomic(dest / "a.png", "a old");
  write_file_atomic(dest / "maps.json", "m old");
  write_file_atomic(dest / "notes.txt", "mine");
  struct stat before{};
  ASSERT_EQ(::stat((dest / "notes.txt").c_str(), &before), 0);

  write_set_killed(dest, "new", "before-swap");
  EXPECT_EQ(contents(dest), (std::map<std::string, std::string>{
                                {"a.png", "a old"}, {"maps.json", "m old"}, {"notes.txt", "mine"}}));
  write_set_killed(dest, "new", "after-swap");
  EXPECT_EQ(contents(dest), (std::map<std::string, std::string>{
                                {"a.png", "a new"}, {"maps.json", "m new"}, {"notes.txt", "mine"}}));
  // The other file is the same file (carried over as a hard link), not a copy.
  struct stat after{};
  ASSERT_EQ(::stat((dest / "notes.txt").c_str(), &after), 0);
  EXPECT_EQ(after.st_ino, before.st_ino);

  // The two killed runs' leftovers are swept by the next run.
  OutputFolder f(dest);
  write_file_atomic(f.file("a.png"), "a third");
  write_file_atomic(f.file("maps.json"), "m third");
  f.commit();
  EXPECT_EQ(contents(dest), (std::map<std::string, std::string>{
                                {"a.png", "a third"}, {"maps.json", "m third"}, {"notes.txt", "mine"}}));
  std::map<std::string, std::string> left;
  for (const auto& e : fs::directory_iterator(dir_)) left[e.path().filename().string()] = "";
  EXPECT_EQ(left.size(), 1u) << "a killed run's temporary folder was not swept";
}

TEST_F(OutputFolderTest, AFolderWithASubFolderIsRefusedBeforeAnyWork) {
  const fs::path dest = dir_ / "out";
  fs::create_directories(dest / "keep");
  try {
    OutputFolder f(dest);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'keep'"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_directory(dest / "keep"));
}

TEST_F(OutputFolderTest, AFailedRunRemovesTheParentFoldersItMade) {
  fs::create_directories(dir_ / "there");
  {
    OutputFolder f(dir_ / "there" / "a" / "b" / "out");
    write_file_atomic(f.file("a.png"), "x");
    // No commit: the command failed.
  }
  EXPECT_FALSE(fs::exists(dir_ / "there" / "a"));
  EXPECT_TRUE(fs::is_directory(dir_ / "there"));
}

TEST_F(OutputFolderTest, ARegularFileIsCalledAFile) {
  write_file_atomic(dir_ / "m.json", "{}");
  try {
    OutputFolder f(dir_ / "m.json");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("is a file, not a folder"), std::string::npos) << what;
    EXPECT_EQ(what.find("not a regular file"), std::string::npos) << what;
  }
}

TEST_F(OutputFolderTest, ANameThatIsAnInputIsRefused) {
  const fs::path dest = dir_ / "out";
  fs::create_directories(dest);
  write_file_atomic(dest / "maps.json", "the model");
  // A hard link elsewhere: the same file by inode under another name.
  ASSERT_EQ(::link((dest / "maps.json").c_str(), (dir_ / "model.json").c_str()), 0);
  set_input_tracking(true);
  read_file(dir_ / "model.json");
  OutputFolder f(dest);
  EXPECT_THROW(f.check_names({"a.png", "maps.json"}), Error);
  EXPECT_NO_THROW(f.check_names({"a.png"}));
  EXPECT_THROW(f.file("maps.json"), Error);
  set_input_tracking(false);
  EXPECT_EQ(read_file(dest / "maps.json"), "the model");
}

// A PID no process has: a child's, after it has been reaped.
pid_t dead_pid() {
  pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return pid;
}

TEST_F(OutputFolderTest, StaleTemporaryFilesOfTheSameTargetAreSwept) {
  const fs::path dead = dir_ / (".model.json.tmp." + std::to_string(dead_pid()) + ".Ab3dEf");
  const fs::path live = dir_ / (".model.json.tmp." + std::to_string(::getpid()) + ".Xy9zQw");
  const fs::path aged = dir_ / (".model.json.tmp." + std::to_string(::getpid()) + ".Old123");
  const fs::path older_form = dir_ / ".model.json.tmpQw12Er";
  const fs::path other = dir_ / (".other.json.tmp." + std::to_string(dead_pid()) + ".Ab3dEf");
  for (const auto& p : {dead, live, aged, older_form, other}) write_file_atomic(p, "left by a killed run");
  // Two hours old: a writer of ours takes milliseconds between link and rename.
  struct timeval tv[2];
  ::gettimeofday(&tv[0], nullptr);
  tv[0].tv_sec -= 7200;
  tv[1] = tv[0];
  ASSERT_EQ(::utimes(aged.c_str(), tv), 0);
  ASSERT_EQ(::utimes(older_form.c_str(), tv), 0);

  write_file_atomic(dir_ / "model.json", "new");
  EXPECT_FALSE(fs::exists(dead)) << "a dead writer's temporary was kept";
  EXPECT_FALSE(fs::exists(aged));
  EXPECT_FALSE(fs::exists(older_form));
  EXPECT_TRUE(fs::exists(live)) << "a live writer's recent temporary was removed";
  EXPECT_TRUE(fs::exists(other)) << "another target's temporary was removed";
}

}  // namespace
}  // namespace posemap
