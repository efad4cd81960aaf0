// Helpers shared by the test programs.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace posemap::testing {

// ../shared/mocap beside the clone; tests that need it call
// POSEMAP_REQUIRE_MOCAP() and skip, saying why, when it is absent.
inline std::filesystem::path mocap_dir() {
  if (const char* env = std::getenv("POSEMAP_MOCAP_DIR")) return env;
  return POSEMAP_TEST_MOCAP_DIR;
}
inline std::filesystem::path bench_dir() {
  if (const char* env = std::getenv("POSEMAP_BENCH_DIR")) return env;
  return POSEMAP_TEST_BENCH_DIR;
}
inline std::filesystem::path source_dir() { return POSEMAP_TEST_SOURCE_DIR; }
inline std::filesystem::path posemap_binary() { return POSEMAP_TEST_BINARY; }

}  // namespace posemap::testing

#define POSEMAP_REQUIRE_MOCAP()                                                       \
  do {                                                                                \
    if (!std::filesystem::is_directory(::posemap::testing::mocap_dir()))              \
      GTEST_SKIP() << "shared mocap folder " << ::posemap::testing::mocap_dir()       \
                   << " is absent (it sits beside the clone as ../shared/mocap)";     \
  } while (0)

#define POSEMAP_REQUIRE_BENCH()                                                       \
  do {                                                                                \
    if (!std::filesystem::is_directory(::posemap::testing::bench_dir()))              \
      GTEST_SKIP() << "shared bench folder " << ::posemap::testing::bench_dir()       \
                   << " is absent (it sits beside the clone as ../shared/bench)";     \
  } while (0)
