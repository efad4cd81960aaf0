#include "base/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "base/error.h"

namespace fs = std::filesystem;

TEST(AtomicFile, WritesWholeFileAndLeavesNoTemporary) {
  fs::path dir = fs::temp_directory_path() / "posemap_atomic_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::path p = dir / "out.txt";
  posemap::write_file_atomic(p, "hello\n");
  EXPECT_EQ(posemap::read_file(p), "hello\n");
  posemap::write_file_atomic(p, "second");
  EXPECT_EQ(posemap::read_file(p), "second");
  int entries = 0;
  for ([[maybe_unused]] auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, MissingFolderIsAnErrorNamingThePath) {
  try {
    posemap::write_file_atomic("/nonexistent-posemap-dir/x.txt", "x");
    FAIL() << "expected an error";
  } catch (const posemap::Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-posemap-dir"), std::string::npos);
  }
}

TEST(AtomicFile, ReadingAMissingFileNamesIt) {
  EXPECT_THROW(posemap::read_file("/nonexistent-posemap-file.bvh"), posemap::Error);
}

// Issue 25: outputs follow the umask and keep the mode of the file they replace.
class AtomicFileModes : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("posemap_atomic_modes_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    old_umask_ = ::umask(022);
  }
  void TearDown() override {
    ::umask(old_umask_);
    fs::remove_all(dir_);
  }
  static unsigned mode_of(const fs::path& p) {
    struct stat st{};
    EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
    return st.st_mode & 07777;
  }
  fs::path dir_;
  mode_t old_umask_ = 022;
};

TEST_F(AtomicFileModes, ANewFileGetsTheUmask) {
  ::umask(077);
  posemap::write_file_atomic(dir_ / "private.json", "{}\n");
  EXPECT_EQ(mode_of(dir_ / "private.json"), 0600u);
  ::umask(022);
  posemap::write_file_atomic(dir_ / "shared.json", "{}\n");
  EXPECT_EQ(mode_of(dir_ / "shared.json"), 0644u);
  ::umask(002);
  posemap::write_file_atomic(dir_ / "group.json", "{}\n");
  EXPECT_EQ(mode_of(dir_ / "group.json"), 0664u);
}

TEST_F(AtomicFileModes, AReplacedFileKeepsItsMode) {
  const fs::path p = dir_ / "model.json";
  posemap::write_file_atomic(p, "old\n");
  ASSERT_EQ(::chmod(p.c_str(), 0600), 0);
  posemap::write_file_atomic(p, "new\n");  // umask 022 would make a new file 0644
  EXPECT_EQ(mode_of(p), 0600u);
  EXPECT_EQ(posemap::read_file(p), "new\n");
  ASSERT_EQ(::chmod(p.c_str(), 0640), 0);
  ::umask(077);
  posemap::write_file_atomic(p, "newer\n");
  EXPECT_EQ(mode_of(p), 0640u);
}

TEST_F(AtomicFileModes, AnOutputFolderGetsTheUmaskOrKeepsTheOldFoldersMode) {
  ::umask(077);
  const fs::path out = dir_ / "maps";
  {
    posemap::OutputFolder folder(out);
    posemap::write_file_atomic(folder.file("a.json"), "1\n");
    folder.commit();
  }
  EXPECT_EQ(mode_of(out), 0700u);
  EXPECT_EQ(mode_of(out / "a.json"), 0600u);
  ::umask(022);
  ASSERT_EQ(::chmod(out.c_str(), 0750), 0);
  {
    posemap::OutputFolder folder(out);  // replaces the set in one exchange
    posemap::write_file_atomic(folder.file("a.json"), "2\n");
    folder.commit();
  }
  EXPECT_EQ(mode_of(out), 0750u);
  EXPECT_EQ(posemap::read_file(out / "a.json"), "2\n");
  EXPECT_THROW(posemap::OutputFolder("-"), posemap::Error);  // not a folder named '-'
  EXPECT_FALSE(fs::exists("-"));
}

// Issue 25: a long command checks its output's folder before it starts.
TEST_F(AtomicFileModes, CheckOutputWritableFindsAMissingOrUnwritableFolder) {
  auto message = [](const fs::path& p) {
    try {
      posemap::check_output_writable(p);
    } catch (const posemap::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  posemap::check_output_writable(dir_ / "model.json");  // a writable folder passes
  posemap::check_output_writable("-");
  EXPECT_TRUE(fs::is_empty(dir_)) << "the probe file was left behind";
  const std::string missing = message(dir_ / "nosuch" / "model.json");
  EXPECT_NE(missing.find((dir_ / "nosuch").string() + " does not exist"), std::string::npos) << missing;
  posemap::write_file_atomic(dir_ / "file", "x");
  const std::string file = message(dir_ / "file" / "model.json");
  EXPECT_NE(file.find("not a folder"), std::string::npos) << file;
  const std::string deeper = message(dir_ / "file" / "sub" / "model.json");
  EXPECT_NE(deeper.find("not a folder"), std::string::npos) << deeper;
  EXPECT_EQ(message(dir_ / "file"), "");  // an existing regular file is replaced, fine
  fs::create_directories(dir_ / "ro");
  ASSERT_EQ(::chmod((dir_ / "ro").c_str(), 0555), 0);
  if (::geteuid() != 0) {  // root writes into a read-only folder anyway
    const std::string ro = message(dir_ / "ro" / "model.json");
    EXPECT_NE(ro.find("cannot write into folder " + (dir_ / "ro").string()), std::string::npos) << ro;
  }
  ::chmod((dir_ / "ro").c_str(), 0755);
}
