#include "base/interrupt.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <pthread.h>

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
std::atomic<int> g_soft_signal{0};

// The signals the handler takes (SIGHUP: a closed terminal or ssh session,
// which must not lose a training run either).
constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};

void add_signals(sigset_t* set) {
  for (int s : kSignals) sigaddset(set, s);
}

void write_err(const char* s) {
  ssize_t r = ::write(STDERR_FILENO, s, std::strlen(s));
  (void)r;
}

// Empties a folder one level deep and removes it, with async-signal-safe
// calls only (open, getdents64, unlinkat, rmdir): a file the registry never
// saw (a library's own temporary, say) must not keep the folder alive.
void remove_folder(const char* path) {
  int fd = ::open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    alignas(8) char buf[4096];
    for (;;) {
      long n = ::syscall(SYS_getdents64, fd, buf, sizeof buf);
      if (n <= 0) break;
      for (long off = 0; off < n;) {
        // struct linux_dirent64: u64 ino, s64 off, u16 reclen, u8 type, name
        unsigned short reclen = 0;
        std::memcpy(&reclen, buf + off + 16, sizeof reclen);
        const char* name = buf + off + 19;
        if (std::strcmp(name, ".") != 0 && std::strcmp(name, "..") != 0) {
          if (::unlinkat(fd, name, 0) != 0) ::unlinkat(fd, name, AT_REMOVEDIR);
        }
        off += reclen;
      }
    }
    ::close(fd);
  }
  ::rmdir(path);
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
    if (p && ::unlink(p) != 0) remove_folder(p);
  }
}

extern "C" void on_signal(int sig) {
  std::atomic<bool>* soft = g_soft.exchange(nullptr);
  if (soft) {
    g_soft_signal.store(sig);
    soft->store(true);
    if (sig == SIGHUP) {
      // The terminal is gone: a write into its pipe must fail, not kill.
      struct sigaction ign{};
      ign.sa_handler = SIG_IGN;
      sigemptyset(&ign.sa_mask);
      ::sigaction(SIGPIPE, &ign, nullptr);
    }
    write_err(sig == SIGINT    ? "\nposemap: interrupted: stopping after this step and writing what there is "
                                 "(Ctrl-C again to quit at once)\n"
              : sig == SIGHUP ? "\nposemap: hangup: stopping after this step and writing what there is "
                                "(send again to quit at once)\n"
                              : "\nposemap: terminated: stopping after this step and writing what there is "
                                "(send again to quit at once)\n");
    return;
  }
  remove_temporaries();
  // The usual status of a signal death (130 / 143 / 129 in a shell).
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

}  // namespace

void install_interrupt_handler() {
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  add_signals(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  for (int s : kSignals) {
    struct sigaction old{};
    if (::sigaction(s, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;  // nohup, `cmd &`
    ::sigaction(s, &sa, nullptr);
  }
}

int soft_stop_signal() { return g_soft_signal.load(); }

void end_by_signal(int sig) {
  std::fflush(stdout);
  std::fflush(stderr);
  remove_temporaries();
  ::signal(sig, SIG_DFL);
  sigset_t only;
  sigemptyset(&only);
  sigaddset(&only, sig);
  ::pthread_sigmask(SIG_UNBLOCK, &only, nullptr);
  ::raise(sig);
  ::_exit(128 + sig);  // should raise() return
}

SignalHold::SignalHold() {
  static_assert(sizeof(sigset_t) <= sizeof(old_));
  sigset_t block;
  sigemptyset(&block);
  add_signals(&block);
  ::pthread_sigmask(SIG_BLOCK, &block, reinterpret_cast<sigset_t*>(old_));
}

SignalHold::~SignalHold() { ::pthread_sigmask(SIG_SETMASK, reinterpret_cast<sigset_t*>(old_), nullptr); }

SoftStop::SoftStop(std::atomic<bool>* flag) {
  g_soft_signal.store(0);
  g_soft.store(flag);
}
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
