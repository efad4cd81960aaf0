// The progress line when stderr is not a terminal (as under CTest): plain
// lines, throttled, the last one always shown, nothing when disabled.
#include "base/progress.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

namespace posemap {
namespace {

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

TEST(Progress, PlainLinesAreThrottledButTheLastIsShown) {
  if (::isatty(STDERR_FILENO)) GTEST_SKIP() << "stderr is a terminal: the line updates in place";
  ::testing::internal::CaptureStderr();
  {
    Progress p("training", 10);
    for (long i = 1; i <= 10; ++i) p.update(i, "objective -1");
    p.finish("done in no time");
  }
  std::string out = ::testing::internal::GetCapturedStderr();
  // The first update prints at once, the ones within 2 s of it do not, the
  // last (done == total) always does, then the closing message.
  EXPECT_EQ(count_lines(out), 3) << out;
  EXPECT_NE(out.find("training 1/10 elapsed"), std::string::npos) << out;
  EXPECT_NE(out.find("training 10/10 elapsed"), std::string::npos) << out;
  EXPECT_NE(out.find("remaining"), std::string::npos) << out;
  EXPECT_NE(out.find("  objective -1"), std::string::npos) << out;
  EXPECT_EQ(out.substr(out.size() - 16), "done in no time\n");
  EXPECT_EQ(out.find("training 5/10"), std::string::npos) << out;
}

TEST(Progress, UnknownTotalShowsCountWithoutRemainingTime) {
  if (::isatty(STDERR_FILENO)) GTEST_SKIP() << "stderr is a terminal";
  ::testing::internal::CaptureStderr();
  {
    Progress p("reading", 0);
    p.update(7);
  }
  std::string out = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(out.find("reading 7 elapsed"), std::string::npos) << out;
  EXPECT_EQ(out.find("remaining"), std::string::npos) << out;
}

TEST(Progress, DisabledPrintsNothingAndFinishesOnce) {
  ::testing::internal::CaptureStderr();
  {
    Progress p("quiet", 3, false);
    p.update(1);
    p.update(3);
    p.finish("not shown");
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  if (::isatty(STDERR_FILENO)) return;
  ::testing::internal::CaptureStderr();
  {
    Progress p("loud", 3);
    p.finish("once");
    p.finish("twice");
  }  // the destructor does not finish again
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "once\n");
}

TEST(Progress, ElapsedTimeDoesNotGoBackwards) {
  Progress p("t", 1, false);
  double a = p.elapsed_seconds();
  double b = p.elapsed_seconds();
  EXPECT_GE(a, 0.0);
  EXPECT_GE(b, a);
}

}  // namespace
}  // namespace posemap
