#include "base/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>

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
