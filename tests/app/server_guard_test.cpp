// The studio against other web pages and bad clients (issue 14): a foreign
// Origin cannot change state, a foreign Host (DNS rebinding) gets nothing,
// JSON routes take JSON only, a chunked body cannot pass the body limit and
// 200 idle or trickling sockets do not starve a normal request.  Everything
// runs on loopback with bounded loops.
#include "app/server.h"
#include "app/server_fixture.h"
#include "app/server_guard.h"
#include "base/atomic_file.h"
#include "gp/train_estimate.h"
#include "motion/bvh.h"
#include "motion/samples.h"
#include "test_support.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <httplib.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

namespace posemap::app {
namespace {

using nlohmann::json;

struct Fixture : testing::ServerFixture {
  explicit Fixture(std::size_t max_body = 1024 * 1024) : ServerFixture(max_body) {}
};

int connect_loopback(int port) {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

std::string error_of(const httplib::Result& r) {
  const json j = json::parse(r->body, nullptr, false);
  return j.is_object() && j.contains("error") ? j["error"].get<std::string>() : r->body;
}

std::size_t clip_count(httplib::Client& c) { return json::parse(c.Get("/api/clips")->body)["clips"].size(); }

TEST(ServerGuard, ForeignOriginCannotChangeState) {
  Fixture f;
  auto c = f.client();
  const httplib::Headers evil = {{"Origin", "http://evil.example"}};
  // The attack of the audit: a "simple" text/plain POST that needs no CORS
  // preflight, from another page.
  auto r = c.Post("/api/clips/samples", evil, "{}", "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << r->body;
  EXPECT_NE(error_of(r).find("evil.example"), std::string::npos) << r->body;
  auto t = c.Post("/api/train", evil, "{}", "application/json");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->status, 403) << t->body;
  auto up = c.Post("/api/clips?name=x", evil, "HIERARCHY", "text/plain");
  ASSERT_TRUE(up);
  EXPECT_EQ(up->status, 403) << up->body;
  auto del = c.Delete("/api/clips", evil);
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 403) << del->body;
  // A browser's fetch metadata alone also gives a cross-site request away.
  auto site = c.Post("/api/clips/samples", {{"Sec-Fetch-Site", "cross-site"}}, "{}", "application/json");
  ASSERT_TRUE(site);
  EXPECT_EQ(site->status, 403) << site->body;
  auto null_origin = c.Post("/api/clips/samples", {{"Origin", "null"}}, "{}", "application/json");
  ASSERT_TRUE(null_origin);
  EXPECT_EQ(null_origin->status, 403) << null_origin->body;
  // Without Origin, a Referer from another site gives it away (item 13).
  auto referer = c.Post("/api/clips/samples", {{"Referer", "http://evil.example/page"}}, "{}", "application/json");
  ASSERT_TRUE(referer);
  EXPECT_EQ(referer->status, 403) << referer->body;
  EXPECT_EQ(clip_count(c), 0u);
  auto own_referer = c.Post("/api/clips?name=r", {{"Referer", fmt::format("http://127.0.0.1:{}/", f.port)}},
                            motion::format_bvh(motion::sample_clips()[0]), "text/plain");
  ASSERT_TRUE(own_referer);
  EXPECT_EQ(own_referer->status, 200) << own_referer->body;
  ASSERT_EQ(c.Delete("/api/clips")->status, 200);

  // The studio page itself (same origin) and scripts without an Origin work.
  const httplib::Headers self = {{"Origin", fmt::format("http://127.0.0.1:{}", f.port)},
                                 {"Sec-Fetch-Site", "same-origin"}};
  auto ok = c.Post("/api/clips/samples", self, "{}", "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200) << ok->body;
  EXPECT_EQ(clip_count(c), 3u);
  // Reading the API from another page is refused too (issue 25 item 8: six
  // cross-site /api/maps?grid=512 cost 10.5 s of CPU), and every answer
  // forbids framing.
  auto foreign_get = c.Get("/api/status", evil);
  ASSERT_TRUE(foreign_get);
  EXPECT_EQ(foreign_get->status, 403) << foreign_get->body;
  auto cross_get = c.Get("/api/maps?grid=512", {{"Sec-Fetch-Site", "cross-site"}});
  ASSERT_TRUE(cross_get);
  EXPECT_EQ(cross_get->status, 403) << cross_get->body;
  auto get = c.Get("/api/status", {{"Sec-Fetch-Site", "same-origin"}});
  ASSERT_TRUE(get);
  EXPECT_EQ(get->status, 200);
  EXPECT_EQ(get->get_header_value("X-Frame-Options"), "DENY");
  EXPECT_NE(get->get_header_value("Content-Security-Policy").find("frame-ancestors 'none'"), std::string::npos);
}

TEST(ServerGuard, JsonRoutesTakeJsonOnly) {
  Fixture f;
  auto c = f.client();
  auto r = c.Post("/api/clips/samples", "{}", "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415) << r->body;
  EXPECT_NE(error_of(r).find("application/json"), std::string::npos) << r->body;
  auto form = c.Post("/api/train", "every=1", "application/x-www-form-urlencoded");
  ASSERT_TRUE(form);
  EXPECT_EQ(form->status, 415) << form->body;
  EXPECT_EQ(clip_count(c), 0u);
  // The text routes (a BVH upload) keep text/plain, as the page sends it.
  auto bvh = c.Post("/api/clips?name=junk", "HIERARCHY\n", "text/plain");
  ASSERT_TRUE(bvh);
  EXPECT_EQ(bvh->status, 400) << bvh->body;  // refused as a bad BVH, not for its type
  auto charset = c.Post("/api/clips/samples", "{}", "application/json; charset=utf-8");
  ASSERT_TRUE(charset);
  EXPECT_EQ(charset->status, 200) << charset->body;
}

TEST(ServerGuard, ForeignHostIsRefused) {
  Fixture f;
  auto c = f.client();
  // DNS rebinding: the page's own name resolves to 127.0.0.1.
  auto r = c.Get("/api/status", {{"Host", fmt::format("evil.example:{}", f.port)}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << r->body;
  EXPECT_NE(error_of(r).find("evil.example"), std::string::npos);
  auto file = c.Get("/api/model/file", {{"Host", "rebind.attacker.test"}});
  ASSERT_TRUE(file);
  EXPECT_EQ(file->status, 403) << file->body;
  for (const std::string& host : {fmt::format("localhost:{}", f.port), fmt::format("127.0.0.1:{}", f.port),
                                 std::string("[::1]:8080"), std::string("LOCALHOST")}) {
    auto ok = c.Get("/api/status", {{"Host", host}});
    ASSERT_TRUE(ok);
    EXPECT_EQ(ok->status, 200) << host << ": " << ok->body;
  }
}

TEST(ServerGuard, HostNames) {
  EXPECT_EQ(host_name_of("LocalHost:8080"), "localhost");
  EXPECT_EQ(host_name_of("[::1]:80"), "::1");
  EXPECT_EQ(host_name_of("127.0.0.1"), "127.0.0.1");
  EXPECT_EQ(host_name_of("a.b:x"), "");
  EXPECT_EQ(host_name_of("[::1"), "");
  EXPECT_EQ(host_name_of("user@evil:80"), "");
}

TEST(ServerGuard, ChunkedBodyCannotPassTheLimit) {
  Fixture f(64 * 1024);
  int fd = connect_loopback(f.port);
  ASSERT_GE(fd, 0);
  const std::string head =
      "POST /api/clips?name=big HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: text/plain\r\n"
      "Transfer-Encoding: chunked\r\n\r\n";
  ASSERT_EQ(::send(fd, head.data(), head.size(), MSG_NOSIGNAL), static_cast<ssize_t>(head.size()));
  // 1 MiB in 16 chunks, 16 times the limit; the server may close early.
  const std::string chunk = fmt::format("{:x}\r\n{}\r\n", 65536, std::string(65536, 'x'));
  for (int i = 0; i < 16; ++i)
    if (::send(fd, chunk.data(), chunk.size(), MSG_NOSIGNAL) < 0) break;
  ::send(fd, "0\r\n\r\n", 5, MSG_NOSIGNAL);
  std::string answer;
  char buf[4096];
  timeval tv{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  // The status line, headers and the JSON body (the server may keep the
  // connection open for a while).
  auto complete = [&] {
    const auto end = answer.find("\r\n\r\n");
    const auto cl = answer.find("Content-Length: ");
    if (end == std::string::npos || cl == std::string::npos) return false;
    return answer.size() >= end + 4 + std::stoul(answer.substr(cl + 16));
  };
  for (ssize_t n; !complete() && (n = ::recv(fd, buf, sizeof buf, 0)) > 0;)
    answer.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  ASSERT_FALSE(answer.empty());
  EXPECT_EQ(answer.substr(0, 12), "HTTP/1.1 411") << answer.substr(0, 300);
  EXPECT_NE(answer.find("Content-Length"), std::string::npos);
  auto c = f.client();
  EXPECT_EQ(clip_count(c), 0u);
}

TEST(ServerGuard, IdleAndTricklingSocketsDoNotStarveARequest) {
  Fixture f;
  // 100 connections that never send a byte and 100 that send a request one
  // byte at a time.
  std::vector<int> idle, trickle;
  for (int i = 0; i < 100; ++i) {
    int a = connect_loopback(f.port), b = connect_loopback(f.port);
    ASSERT_GE(a, 0);
    ASSERT_GE(b, 0);
    idle.push_back(a);
    trickle.push_back(b);
  }
  std::atomic<bool> stop{false};
  std::thread drip([&] {
    const std::string req = "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Padding: ";
    for (std::size_t k = 0; !stop && k < 10000; ++k) {
      for (int fd : trickle) ::send(fd, &req[k % req.size()], 1, MSG_NOSIGNAL);
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // Before the fix a request waited behind them for up to a minute; a client
  // that gives up after 5 s would see no answer.
  auto c = f.client(5);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Get("/api/status");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stop = true;
  drip.join();
  for (int fd : idle) ::close(fd);
  for (int fd : trickle) ::close(fd);
  ASSERT_TRUE(r) << "no answer within 5 s with 200 idle/trickling connections open";
  EXPECT_EQ(r->status, 200);
  std::printf("answered in %.3f s with 100 idle and 100 trickling connections open\n", seconds);
  RecordProperty("seconds", std::to_string(seconds));
}


// Waits until the job leaves "running".
json wait_job(httplib::Client& c) {
  for (int i = 0; i < 3000; ++i) {
    auto r = c.Get("/api/train");
    if (r && r->status == 200) {
      json j = json::parse(r->body);
      if (j["state"] != "running") return j;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return json{{"state", "timeout"}};
}

TEST(ServerLimits, GridCacheLabelsSynthAndTheEveryField) {
  Fixture f;
  auto c = f.client();
  ASSERT_EQ(c.Post("/api/clips/samples", "{}", "application/json")->status, 200);
  auto t = c.Post("/api/train", R"({"every": 6, "iterations": 5})", "application/json");
  ASSERT_EQ(t->status, 202) << t->body;
  ASSERT_EQ(wait_job(c)["state"], "done");

  // Sweeping the grid size keeps at most a few grids (it once held every one).
  for (int g = 10; g < 18; ++g) ASSERT_EQ(c.Get(fmt::format("/api/latent/grid?grid={}", g))->status, 200);
  EXPECT_LE(f.server.cached_grids(), 3u);
  EXPECT_GE(f.server.cached_grids(), 1u);
  ASSERT_EQ(c.Get("/api/latent/grid?grid=10")->status, 200);  // evicted, computed again

  // 2^63 does not wrap to L0.
  auto q = c.Post("/api/query", R"({"labels": [9223372036854775808, 1, 1, 1, 1]})", "application/json");
  ASSERT_TRUE(q);
  EXPECT_EQ(q->status, 400) << q->body;
  EXPECT_NE(error_of(q).find("labels[0]"), std::string::npos) << q->body;

  // 100 keys × 2000 frames is refused before any synthesis.
  json keys = json::array();
  for (int i = 0; i < 100; ++i) keys.push_back({{"x", {0.01 * i, 0.0}}});
  auto s = c.Post("/api/synth", json{{"keys", keys}, {"frames_per_segment", 2000}}.dump(), "application/json");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->status, 400) << s->body;
  EXPECT_NE(error_of(s).find("198000 frames"), std::string::npos) << s->body;

  // Over gp::kSparseAboveRows frames the studio trains the sparse model (no frame cap).
  motion::Clip longer = motion::sample_clips()[0];
  const Eigen::Index n = longer.frames.rows(), rows = gp::kSparseAboveRows + 1;
  motion::FrameMatrix frames(rows, longer.frames.cols());
  for (Eigen::Index r = 0; r < rows; ++r) frames.row(r) = longer.frames.row(r % n);
  longer.frames = frames;
  ASSERT_EQ(c.Delete("/api/clips")->status, 200);
  ASSERT_EQ(c.Post("/api/clips?name=long", motion::format_bvh(longer), "text/plain")->status, 200);
  ASSERT_EQ(c.Post("/api/train", R"({"iterations": 1})", "application/json")->status, 202);
  const json job = wait_job(c);
  EXPECT_EQ(job["state"], "done") << job.dump();
  auto m = c.Get("/api/model");
  ASSERT_EQ(m->status, 200);
  EXPECT_EQ(json::parse(m->body)["gp"], "sparse");
  // Back-constraints exist in both models (the sparse one's on M centres):
  // asking for them keeps the sparse model; dynamics ask for the dense one.
  ASSERT_EQ(c.Post("/api/train", R"({"iterations": 1, "back_constraints": true})", "application/json")->status, 202);
  EXPECT_EQ(wait_job(c)["state"], "done");
  m = c.Get("/api/model");
  ASSERT_EQ(m->status, 200);
  EXPECT_EQ(json::parse(m->body)["gp"], "sparse");
  ASSERT_EQ(c.Post("/api/train", R"({"iterations": 1, "dynamics": "1"})", "application/json")->status, 202);
  EXPECT_EQ(wait_job(c)["state"], "done");
  m = c.Get("/api/model");
  ASSERT_EQ(m->status, 200);
  EXPECT_EQ(json::parse(m->body)["gp"], "dense");
}

}  // namespace
}  // namespace posemap::app
