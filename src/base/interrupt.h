// Ctrl-C and SIGTERM (issue 14).  Every command gets one handler: it removes
// the temporary outputs registered below and ends the program with the
// signal's usual status, so an interrupted command leaves no `.tmp` files or
// half-built output folders behind.  A long job (train) can ask for a soft
// stop instead: the first signal only sets its flag and the job winds down
// and writes what it has; a second signal ends the program at once.
#pragma once

#include <atomic>
#include <string>

namespace posemap {

// Installs the SIGINT/SIGTERM handler (main() calls it once).
void install_interrupt_handler();

// While alive, the first SIGINT/SIGTERM sets `flag` (and says so on stderr)
// instead of ending the program.
class SoftStop {
 public:
  explicit SoftStop(std::atomic<bool>* flag);
  ~SoftStop();
  SoftStop(const SoftStop&) = delete;
  SoftStop& operator=(const SoftStop&) = delete;
};

// While alive, SIGINT/SIGTERM are held back (blocked, delivered when it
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
