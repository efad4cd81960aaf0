// The studio's training job (issue 25): a job started just as the previous
// one ends must not deadlock the studio, cancelling and shutting down must
// not either, and every job started ends done, cancelled or failed, counted
// once.  Tiny jobs (a few frames, two iterations) started back to back, from
// one client and from eight, on the session itself (where the race is
// tightest) and through the HTTP API.  A scenario that hangs fails through a
// watchdog that ends the process (a deadlocked thread cannot be joined).
#include "app/server_session.h"  // first: Eigen before httplib
#include "app/server_fixture.h"
#include "base/atomic_file.h"
#include "motion/bvh.h"
#include "test_support.h"

#include <httplib.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace posemap::app {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using studio::HttpError;
using studio::Session;

// Each scenario stops after this many jobs or this long, whichever comes
// first (a release build gets to the jobs, the sanitizer builds to the time);
// one still running kWatchdog later has hung.
constexpr int kJobs = 2000;
constexpr auto kBudget = std::chrono::seconds(8);
constexpr auto kWatchdog = std::chrono::seconds(60);
constexpr int kClients = 8;

// Jobs started in the current scenario, for the watchdog's message.
std::atomic<int> g_started{0};

// Runs `scenario` on a thread and waits for it at most kBudget + kWatchdog;
// past that the process exits with a failure, so ctest reports the hang
// instead of waiting for it.
void with_watchdog(const char* what, const std::function<void()>& scenario) {
  std::mutex m;
  std::condition_variable cv;
  bool finished = false;
  g_started = 0;
  std::thread t([&] {
    try {
      scenario();
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": " << e.what();
    }
    std::lock_guard lock(m);
    finished = true;
    cv.notify_all();
  });
  std::unique_lock lock(m);
  if (!cv.wait_for(lock, kBudget + kWatchdog, [&] { return finished; })) {
    std::fprintf(stderr, "FAILED: %s did not finish within %lld s (after %d jobs): the training job deadlocked (issue 25)\n",
                 what, static_cast<long long>(std::chrono::duration_cast<std::chrono::seconds>(kBudget + kWatchdog).count()),
                 g_started.load());
    std::fflush(stderr);
    std::_Exit(1);
  }
  lock.unlock();
  t.join();
}

motion::Clip walk() {
  motion::Clip c = motion::read_bvh(testing::source_dir() / "samples" / "walk.bvh");
  c.name = "walk";
  return c;
}

// About five frames of walk.bvh, two iterations: a job of a few milliseconds.
studio::TrainSettings tiny() {
  studio::TrainSettings t;
  t.every = 20;
  t.iterations = 2;
  return t;
}

ServerOptions options() {
  ServerOptions o;
  o.quiet = true;
  return o;
}

// The job as the session holds it, read at once.
struct Seen {
  int id = 0, ended = 0;
  std::string state;
  bool thread = false;
};
Seen seen(Session& s) {
  std::lock_guard lock(s.job.m);
  return {s.job.id, s.job.ended, s.job.state, s.job_thread.joinable()};
}

bool is_end(const std::string& state) { return state == "done" || state == "cancelled" || state == "failed"; }

// The invariant every look at the job must see: one job at a time, running
// until it is counted as ended, never counted twice.
void check(const Seen& j, const char* where) {
  EXPECT_TRUE(j.id == j.ended || j.id == j.ended + 1) << where << ": job " << j.id << ", " << j.ended << " ended";
  EXPECT_EQ(j.state == "running", j.id == j.ended + 1) << where << ": job " << j.id << " is " << j.state << ", "
                                                        << j.ended << " ended";
}

// Polls (status and the job) until job `id` has ended; returns its state if
// it was still the current job then, "" if a later one had started.
std::string wait_for_end(Session& s, int id) {
  for (;;) {
    const json status = s.job_json(SIZE_MAX);
    const Seen j = seen(s);
    check(j, "while polling");
    if (j.ended >= id) return j.id == id ? j.state : std::string();
    if (status["id"].get<int>() < id) ADD_FAILURE() << "job " << id << " started but the status shows " << status["id"];
    std::this_thread::yield();
  }
}

// One client: start, poll until it ends, start again at once.
TEST(ServerJobs, BackToBackJobsFromOneClient) {
  with_watchdog("start -> poll -> start (one client)", [] {
    Session s(options());
    s.add_clip(walk());
    const auto stop_at = Clock::now() + kBudget;
    int started = 0, done = 0;
    while (started < kJobs && Clock::now() < stop_at) {
      const int id = s.start_job(tiny(), json::object());
      ++g_started;
      ASSERT_EQ(id, ++started);
      const std::string state = wait_for_end(s, id);
      ASSERT_TRUE(is_end(state)) << "job " << id << ": '" << state << "'";
      ASSERT_EQ(state, "done") << s.job_json(SIZE_MAX).dump();
      ++done;
    }
    const Seen j = seen(s);
    EXPECT_EQ(j.id, started);
    EXPECT_EQ(j.ended, started);
    EXPECT_EQ(done, started);
    EXPECT_GE(started, 10) << "too few jobs to tell";
    s.stop_job();
    std::printf("%d jobs back to back\n", started);
  });
}

// Eight clients starting jobs as soon as the current one ends (most get a
// 409) and a ninth cancelling whatever runs: every job the session started
// is counted once as ended, and the last one is not left running.
TEST(ServerJobs, BackToBackJobsFromEightClientsWithCancels) {
  with_watchdog("start -> poll -> start (eight clients)", [] {
    Session s(options());
    s.add_clip(walk());
    const auto stop_at = Clock::now() + kBudget;
    std::atomic<int> started{0}, refused{0}, cancels{0};
    std::atomic<long long> id_sum{0};
    std::vector<std::thread> clients;
    for (int c = 0; c <= kClients; ++c) {
      clients.emplace_back([&, c] {
        while (started.load() < kJobs && Clock::now() < stop_at) {
          if (c == kClients) {  // as POST /api/train/cancel
            {
              std::lock_guard lock(s.job.m);
              if (s.job.state == "running") {
                s.job.keep_partial = (cancels.load() % 2) == 0;
                s.job.cancel = true;
                ++cancels;
              }
            }
            std::this_thread::yield();
            continue;
          }
          int id = 0;
          try {
            id = s.start_job(tiny(), json::object());
          } catch (const HttpError& e) {
            if (e.status != 409) {
              ADD_FAILURE() << e.status << ": " << e.what();
              return;
            }
            ++refused;
            check(seen(s), "after a 409");
            std::this_thread::yield();
            continue;
          }
          ++started;
          ++g_started;
          id_sum += id;
          (void)wait_for_end(s, id);
        }
      });
    }
    for (auto& t : clients) t.join();
    // Let the last job end, then count.
    const Seen before = seen(s);
    if (before.id > 0) (void)wait_for_end(s, before.id);
    const Seen j = seen(s);
    EXPECT_EQ(j.id, started.load());
    EXPECT_EQ(j.ended, started.load());
    const long long n = started.load();
    EXPECT_EQ(id_sum.load(), n * (n + 1) / 2) << "each id is handed out once";
    EXPECT_TRUE(j.id == 0 || is_end(j.state)) << j.state;
    EXPECT_GE(started.load(), 10) << "too few jobs to tell";
    s.stop_job();
    std::printf("%d jobs from %d clients (%d starts refused with 409, %d cancel requests)\n", started.load(), kClients,
                refused.load(), cancels.load());
  });
}

// Shutting down (stop_job, as StudioServer::stop and SIGTERM) while clients
// start jobs back to back, at a different moment each round: it returns,
// leaves no thread to join and no job running, and later starts get a 503.
TEST(ServerJobs, StopWhileJobsStartAndEnd) {
  with_watchdog("stop_job while jobs start", [] {
    const auto stop_at = Clock::now() + kBudget / 2;
    int rounds = 0;
    for (; rounds < 200 && Clock::now() < stop_at; ++rounds) {
      Session s(options());
      s.add_clip(walk());
      std::atomic<bool> go{true};
      std::vector<std::thread> clients;
      for (int c = 0; c < 3; ++c) {
        clients.emplace_back([&] {
          while (go.load()) {
            try {
              (void)s.start_job(tiny(), json::object());
            } catch (const HttpError& e) {
              if (e.status == 503) return;
              if (e.status != 409) ADD_FAILURE() << e.status << ": " << e.what();
            }
            std::this_thread::yield();
          }
        });
      }
      std::this_thread::sleep_for(std::chrono::microseconds(100 * (rounds % 50)));
      s.stop_job();
      const Seen j = seen(s);
      EXPECT_FALSE(j.thread) << "round " << rounds << ": a job thread is left after stop_job";
      EXPECT_EQ(j.ended, j.id) << "round " << rounds;
      EXPECT_TRUE(j.id == 0 || is_end(j.state)) << "round " << rounds << ": " << j.state;
      try {
        (void)s.start_job(tiny(), json::object());
        ADD_FAILURE() << "round " << rounds << ": a job started after stop_job";
      } catch (const HttpError& e) {
        EXPECT_EQ(e.status, 503) << e.what();
      }
      go = false;
      for (auto& t : clients) t.join();
      // A start that joined the previous thread may have raced stop_job: the
      // session still ends with nothing to join (else ~thread terminates).
      EXPECT_FALSE(seen(s).thread) << "round " << rounds;
    }
    EXPECT_GE(rounds, 5);
  });
}

// The same through the API, as the issue's clients did: POST /api/train, poll
// GET /api/train and /api/status (each must answer), POST again; the 202s
// count the jobs, and the last job's id must equal that count.
TEST(ServerJobs, BackToBackJobsThroughTheApi) {
  testing::ServerFixture fx(8 * 1024 * 1024);
  {
    auto c = fx.client();
    auto up = c.Post("/api/clips?name=walk", read_file(testing::source_dir() / "samples" / "walk.bvh"), "text/plain");
    ASSERT_TRUE(up);
    ASSERT_EQ(up->status, 200) << up->body;
  }
  const std::string body = R"({"every": 20, "iterations": 2})";
  for (const int clients : {1, kClients}) {
    const std::string what = clients == 1 ? "the API, one client" : "the API, eight clients";
    with_watchdog(what.c_str(), [&] {
      const auto stop_at = Clock::now() + kBudget / 2;
      std::atomic<int> accepted{0}, answers{0};
      int before = 0;
      {
        auto c = fx.client();
        auto r = c.Get("/api/train");
        ASSERT_TRUE(r);
        before = json::parse(r->body)["id"].get<int>();
      }
      std::vector<std::thread> threads;
      for (int k = 0; k < clients; ++k) {
        threads.emplace_back([&] {
          auto c = fx.client(20);
          while (accepted.load() < kJobs / 4 && Clock::now() < stop_at) {
            auto t = c.Post("/api/train", body, "application/json");
            if (!t) {
              ADD_FAILURE() << "POST /api/train: no answer";
              return;
            }
            if (t->status == 202) {
              ++accepted;
              ++g_started;
            }
            else if (t->status != 409) {
              ADD_FAILURE() << "POST /api/train: " << t->status << " " << t->body;
              return;
            }
            for (;;) {
              auto st = c.Get("/api/status");
              auto r = c.Get("/api/train?since=100000000");
              if (!st || !r || st->status != 200 || r->status != 200) {
                ADD_FAILURE() << "the status went unanswered after " << accepted.load() << " jobs";
                return;
              }
              answers += 2;
              if (json::parse(r->body)["state"] != "running") break;
            }
          }
        });
      }
      for (auto& t : threads) t.join();
      auto c = fx.client();
      json j;
      for (;;) {
        auto r = c.Get("/api/train");
        ASSERT_TRUE(r);
        j = json::parse(r->body);
        if (j["state"] != "running") break;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      EXPECT_EQ(j["id"].get<int>() - before, accepted.load()) << j.dump();
      EXPECT_TRUE(is_end(j["state"].get<std::string>())) << j.dump();
      EXPECT_GE(accepted.load(), 5) << "too few jobs to tell";
      std::printf("%s: %d jobs, %d status answers\n", what.c_str(), accepted.load(), answers.load());
    });
  }
}

}  // namespace
}  // namespace posemap::app
