// The signal handler of base/interrupt.h in a child process: a soft stop
// takes the first signal and a second one ends the program; temporaries
// registered at that moment are removed.
#include "base/interrupt.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>

namespace posemap {
namespace {

namespace fs = std::filesystem;

// Runs `body` in a child; returns its wait status.
template <typename F>
int in_child(F body) {
  pid_t pid = ::fork();
  if (pid == 0) {
    body();
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

TEST(Interrupt, FirstSignalStopsSoftlySecondEndsAtOnceRemovingTemporaries) {
  const fs::path dir = fs::temp_directory_path() / ("posemap_interrupt_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path folder = dir / ".out.tmp1", file = folder / "a.png";
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {  // SIGHUP as SIGTERM (issue 25)
    fs::create_directories(folder);
    std::ofstream(file) << "partial";
    const int status = in_child([&] {
      install_interrupt_handler();
      TempRegistration f(folder.string()), g(file.string());
      std::atomic<bool> stop{false};
      SoftStop soft(&stop);
      ::raise(sig);
      if (!stop.load()) ::_exit(3);  // the first signal did not set the flag
      if (soft_stop_signal() != sig) ::_exit(5);
      ::raise(sig);                  // the second must end the program here
      ::_exit(4);
    });
    ASSERT_TRUE(WIFSIGNALED(status)) << "signal " << sig << ": exit status " << WEXITSTATUS(status);
    EXPECT_EQ(WTERMSIG(status), sig);
    EXPECT_FALSE(fs::exists(file)) << "signal " << sig;
    EXPECT_FALSE(fs::exists(folder)) << "signal " << sig;
  }
  // Released registrations are left alone.
  fs::create_directories(folder);
  const int status = in_child([&] {
    install_interrupt_handler();
    TempRegistration f(folder.string());
    f.release();
    ::raise(SIGTERM);
  });
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_TRUE(fs::exists(folder));
  fs::remove_all(dir);
}

// A job that stopped softly ends as killed by its signal after writing
// (130 / 143 / 129 in a shell), so `posemap train && next` does not go on.
TEST(Interrupt, EndBySignalEndsAsKilledByTheSignal) {
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    const int status = in_child([&] {
      install_interrupt_handler();
      std::atomic<bool> stop{false};
      SoftStop soft(&stop);
      ::raise(sig);
      if (!stop.load()) ::_exit(3);
      end_by_signal(soft_stop_signal());
    });
    ASSERT_TRUE(WIFSIGNALED(status)) << "signal " << sig << ": exit status " << WEXITSTATUS(status);
    EXPECT_EQ(WTERMSIG(status), sig);
  }
}

// A signal ignored when posemap starts (nohup) stays ignored.
TEST(Interrupt, AnIgnoredSignalStaysIgnored) {
  const int status = in_child([] {
    ::signal(SIGHUP, SIG_IGN);
    install_interrupt_handler();
    std::atomic<bool> stop{false};
    SoftStop soft(&stop);
    ::raise(SIGHUP);
    ::_exit(stop.load() ? 6 : 0);  // the handler took it: nohup would not hold
  });
  ASSERT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace posemap
