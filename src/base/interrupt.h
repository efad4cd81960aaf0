// Ctrl-C, SIGTERM and SIGHUP (issues 14 and 25).  Every command gets one
// handler: it removes the temporary outputs registered below and ends the
// program with the signal's usual status, so an interrupted command leaves
// no `.tmp` files or half-built output folders behind.  A long job (train)
// can ask for a soft stop instead: the first signal only sets its flag and
// the job winds down and writes what it has, then ends as killed by that
// signal (end_by_signal: 130, 143 or 129 in a shell, so `train && next`
// does not go on); a second signal ends the program at once.  A signal
// ignored when posemap starts (nohup, a script's background job) stays
// ignored.
#pragma once

#include <atomic>
#include <string>

namespace posemap {

// Installs the SIGINT/SIGTERM/SIGHUP handler (main() calls it once).
void install_interrupt_handler();

// While alive, the first SIGINT/SIGTERM/SIGHUP sets `flag` (and says so on
// stderr) instead of ending the program.  After a SIGHUP, SIGPIPE is ignored:
// a closed terminal's pipe (`train | tee log`) must not kill the job while it
// writes its model.
class SoftStop {
 public:
  explicit SoftStop(std::atomic<bool>* flag);
  ~SoftStop();
  SoftStop(const SoftStop&) = delete;
  SoftStop& operator=(const SoftStop&) = delete;
};

// The signal that set a soft stop's flag (0: none yet).
int soft_stop_signal();

// Thrown by a job that stopped softly and wrote its output; main() catches it
// and calls end_by_signal.
struct EndBySignal {
  int signal = 0;
};

// Flushes standard output and error and ends the program as killed by `sig`
// (its default action), or with status 128 + sig if that does not end it.
[[noreturn]] void end_by_signal(int sig);

// While alive, SIGINT/SIGTERM/SIGHUP are held back (blocked, delivered when it
// ends).  Wrap "create a temporary, then register it" in one so a signal
// cannot fall between the two and leave an unregistered temporary.
class SignalHold {
 public:
  SignalHold();
  ~SignalHold();
  SignalHold(const SignalHold&) = delete;
  SignalHold& operator=(const SignalHold&) = delete;

 private:
  unsigned long long old_[16];  // the previous mask (a sigset_t, kept opaque here)
};

// A path removed (unlink, or for a folder: the files in it, then rmdir) if a signal ends
// the program while the registration is alive.  Registrations are undone in
// reverse order, so files registered after their folder go first.
class TempRegistration {
 public:
  TempRegistration() = default;
  explicit TempRegistration(const std::string& path);
  ~TempRegistration();
  TempRegistration(TempRegistration&& o) noexcept;
  TempRegistration& operator=(TempRegistration&& o) noexcept;
  TempRegistration(const TempRegistration&) = delete;
  TempRegistration& operator=(const TempRegistration&) = delete;
  void release();  // the path is no longer temporary (renamed into place)

 private:
  int slot_ = -1;
};

}  // namespace posemap
