// A small work queue over an index range, shared by the layers that split
// independent work over threads (the sparse model's row chunks, the maps'
// body parts).  Each index runs exactly once, so results written per index
// are the same for any thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace posemap {

// Runs f(i) for i in [0, count) on up to `threads` workers (the caller's
// thread is one of them); the first exception is rethrown once all stop,
// and no index is started after it.
template <typename F>
void parallel_for(int count, int threads, F&& f) {
  threads = std::clamp(threads, 1, std::max(1, count));
  if (threads == 1) {
    for (int i = 0; i < count; ++i) f(i);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex m;
  auto work = [&] {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= count) return;
      try {
        f(i);
      } catch (...) {
        std::lock_guard lock(m);
        if (!error) error = std::current_exception();
        next = count;
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace posemap
