#include "base/interrupt.h"

#include <fcntl.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <mutex>

namespace posemap {

namespace {

// Fixed slots so the handler only reads memory and calls unlink/rmdir
// (async-signal-safe).  A slot holds a heap copy of the path while in use.
constexpr int kSlots = 256;
std::atomic<char*> g_paths[kSlots];
std::atomic<int> g_order[kSlots];  // registration order, for reverse removal
std::atomic<int> g_counter{0};
std::mutex g_slot_mutex;  // registration only, never taken in the handler

std::atomic<std::atomic<bool>*> g_soft{nullptr};

void write_err(const char* s) {
  ssize_t r = ::write(STDERR_FILENO, s, std::strlen(s));
  (void)r;
}

void remove_temporaries() {
  // Reverse registration order: files inside a temporary folder first.
  for (;;) {
    int best = -1, best_order = -1;
    for (int i = 0; i < kSlots; ++i) {
      if (g_paths[i].load() && g_order[i].load() > best_order) {
        best = i;
        best_order = g_order[i].load();
      }
    }
    if (best < 0) return;
    char* p = g_paths[best].exchange(nullptr);
    if (p && ::unlink(p) != 0) ::rmdir(p);
  }
}

extern "C" void on_signal(int sig) {
  std::atomic<bool>* soft = g_soft.exchange(nullptr);
  if (soft) {
    soft->store(true);
    write_err(sig == SIGTERM ? "\nposemap: terminated: stopping after this step and writing what there is "
                               "(send again to quit at once)\n"
                             : "\nposemap: interrupted: stopping after this step and writing what there is "
                               "(Ctrl-C again to quit at once)\n");
    return;
  }
  remove_temporaries();
  // The usual status of a signal death (130 / 143 in a shell).
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

}  // namespace

void install_interrupt_handler() {
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaddset(&sa.sa_mask, SIGINT);
  sigaddset(&sa.sa_mask, SIGTERM);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

SoftStop::SoftStop(std::atomic<bool>* flag) { g_soft.store(flag); }
SoftStop::~SoftStop() { g_soft.store(nullptr); }

TempRegistration::TempRegistration(const std::string& path) {
  std::lock_guard lock(g_slot_mutex);
  for (int i = 0; i < kSlots; ++i) {
    if (!g_paths[i].load()) {
      char* copy = new char[path.size() + 1];
      std::memcpy(copy, path.c_str(), path.size() + 1);
      g_order[i].store(g_counter.fetch_add(1));
      g_paths[i].store(copy);
      slot_ = i;
      return;
    }
  }
  // All slots busy (a server writing hundreds of files at once): the path
  // is still removed on every ordinary exit path, only not on a signal.
}

TempRegistration::~TempRegistration() { release(); }

TempRegistration::TempRegistration(TempRegistration&& o) noexcept : slot_(o.slot_) { o.slot_ = -1; }

TempRegistration& TempRegistration::operator=(TempRegistration&& o) noexcept {
  if (this != &o) {
    release();
    slot_ = o.slot_;
    o.slot_ = -1;
  }
  return *this;
}

void TempRegistration::release() {
  if (slot_ < 0) return;
  char* p = g_paths[slot_].exchange(nullptr);
  // The handler may have taken it (the program is ending then).
  delete[] p;
  slot_ = -1;
}

}  // namespace posemap
