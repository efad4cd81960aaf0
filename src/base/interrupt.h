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

// A path removed (unlink, or rmdir for an empty folder) if a signal ends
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
