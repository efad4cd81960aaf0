// The studio's access token, HTTP layer and caps (issue 25 items 4, 8, 13):
// API requests need the per-run token; Range is ignored; heads, bodies,
// concurrent bodies, connections, clips and model uploads are capped with a
// JSON 4xx/5xx before anything large is read or built; the papercuts of
// item 13; the request log escapes control bytes.  All on loopback.
#include "app/server.h"
#include "app/server_fixture.h"
#include "motion/bvh.h"
#include "motion/samples.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <httplib.h>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace posemap::app {
namespace {

using nlohmann::json;

struct Server : testing::ServerFixture {
  explicit Server(std::size_t max_body = 1024 * 1024) : ServerFixture(max_body) {}
  Server(const ServerOptions& o) : ServerFixture(o) {}
};

ServerOptions options_with(void (*change)(ServerOptions&)) {
  ServerOptions o = testing::ServerFixture::options(1024 * 1024);
  change(o);
  return o;
}

int connect_to(int port) {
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
  timeval tv{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return fd;
}

// Reads one answer (status line, headers and a Content-Length body), or what
// came before the peer closed.
std::string read_answer(int fd) {
  std::string answer;
  char buf[4096];
  auto complete = [&] {
    const auto end = answer.find("\r\n\r\n");
    if (end == std::string::npos) return false;
    const auto cl = answer.find("Content-Length: ");
    if (cl == std::string::npos || cl > end) return answer.compare(0, 12, "HTTP/1.1 100") == 0;
    return answer.size() >= end + 4 + std::stoul(answer.substr(cl + 16));
  };
  for (ssize_t n; !complete() && (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) answer.append(buf, static_cast<std::size_t>(n));
  return answer;
}

std::string send_and_read(int port, const std::string& request) {
  const int fd = connect_to(port);
  if (fd < 0) return "(no connection)";
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string a = read_answer(fd);
  ::close(fd);
  return a;
}

std::string status_line(const std::string& answer) { return answer.substr(0, answer.find("\r\n")); }

std::string error_of(const httplib::Result& r) {
  const json j = json::parse(r->body, nullptr, false);
  return j.is_object() && j.contains("error") ? j["error"].get<std::string>() : r->body;
}

std::string sample_bvh() { return motion::format_bvh(motion::sample_clips()[0]); }

// ---------------------------------------------------------------- token

TEST(ServerToken, ApiRequestsNeedTheToken) {
  Server f;
  const std::string token = f.server.token();
  ASSERT_EQ(token.size(), 48u);
  EXPECT_NE(f.server.url().find("/?token=" + token), std::string::npos) << f.server.url();
  auto anon = f.anonymous_client();
  auto r = anon.Get("/api/status");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401) << r->body;
  EXPECT_NE(error_of(r).find("access token"), std::string::npos) << r->body;
  EXPECT_EQ(anon.Post("/api/clips/samples", "{}", "application/json")->status, 401);
  auto page = anon.Get("/");
  EXPECT_EQ(page->status, 401);
  EXPECT_NE(page->body.find("access token"), std::string::npos);
  EXPECT_EQ(anon.Get("/api/status", {{"X-Posemap-Token", token + "x"}})->status, 401);
  EXPECT_EQ(anon.Get("/api/status", {{"Authorization", "Bearer " + token.substr(1)}})->status, 401);
  // Every way of sending it.
  EXPECT_EQ(f.client().Get("/api/status")->status, 200);
  EXPECT_EQ(anon.Get("/api/status", {{"X-Posemap-Token", token}})->status, 200);
  const std::string cookie = fmt::format("posemap_token_{}", f.port);
  EXPECT_EQ(anon.Get("/api/status", {{"Cookie", "a=b; " + cookie + "=" + token}})->status, 200);
  // The first load with ?token= sets the cookie, for the page's own requests.
  auto load = anon.Get("/?token=" + token);
  ASSERT_TRUE(load);
  const std::string set = load->get_header_value("Set-Cookie");
  EXPECT_EQ(set.rfind(cookie + "=" + token + ";", 0), 0u) << set;
  EXPECT_NE(set.find("HttpOnly"), std::string::npos) << set;
  EXPECT_NE(set.find("SameSite=Strict"), std::string::npos) << set;
  // Two servers have two tokens.
  Server g;
  EXPECT_NE(g.server.token(), token);
}

TEST(ServerToken, NoTokenServesAnyone) {
  Server f(options_with([](ServerOptions& o) { o.token = false; }));
  EXPECT_TRUE(f.server.token().empty());
  EXPECT_EQ(f.server.url().find("token"), std::string::npos);
  EXPECT_EQ(f.anonymous_client().Get("/api/status")->status, 200);
}

// ---------------------------------------------------------------- HTTP

TEST(ServerHttp, RangeHeadersAreIgnored) {
  Server f;
  auto c = f.client();
  auto plain = c.Get("/api");
  ASSERT_TRUE(plain);
  std::string ranges = "bytes=0-";
  for (int i = 0; i < 500; ++i) ranges += ",0-";
  auto r = c.Get("/api", {{"Range", ranges}});
  ASSERT_TRUE(r);
  // The packaged httplib answered 206 with the body once per range.
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body.size(), plain->body.size());
}

TEST(ServerHttp, OversizedHeadsGet431) {
  Server f;
  const std::string auth = "Authorization: Bearer " + f.server.token() + "\r\n";
  const std::string one = "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n" + auth + "X-Big: " +
                          std::string(40 * 1024, 'a') + "\r\n\r\n";
  EXPECT_EQ(status_line(send_and_read(f.port, one)), "HTTP/1.1 431 Request Header Fields Too Large");
  std::string many = "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n" + auth;
  for (int i = 0; i < 400; ++i) many += fmt::format("X-H{}: {}\r\n", i, std::string(100, 'b'));
  EXPECT_EQ(status_line(send_and_read(f.port, many + "\r\n")), "HTTP/1.1 431 Request Header Fields Too Large");
  const std::string ok = "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n" + auth + "Connection: close\r\n\r\n";
  EXPECT_EQ(status_line(send_and_read(f.port, ok)), "HTTP/1.1 200 OK");
}

TEST(ServerHttp, PostWithoutContentLengthGets411) {
  Server f;
  const std::string req = "POST /api/clips/samples HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " +
                          f.server.token() + "\r\nContent-Type: application/json\r\n\r\n";
  const std::string a = send_and_read(f.port, req);
  EXPECT_EQ(status_line(a), "HTTP/1.1 411 Length Required") << a;
  EXPECT_NE(a.find("Content-Length"), std::string::npos);
}

TEST(ServerHttp, ExpectContinueGetsTheRefusalNotContinue) {
  Server f(64 * 1024);
  const std::string auth = "Authorization: Bearer " + f.server.token() + "\r\n";
  const std::string big = "POST /api/clips?name=big HTTP/1.1\r\nHost: 127.0.0.1\r\n" + auth +
                          "Content-Type: text/plain\r\nContent-Length: 1000000\r\nExpect: 100-continue\r\n\r\n";
  const std::string a = send_and_read(f.port, big);
  EXPECT_EQ(status_line(a), "HTTP/1.1 413 Payload Too Large") << a.substr(0, 300);
  EXPECT_NE(a.find("65536"), std::string::npos) << a;
  // An upload that is accepted gets its 100 Continue, then the answer.
  const std::string bvh = sample_bvh();
  const int fd = connect_to(f.port);
  ASSERT_GE(fd, 0);
  const std::string head = fmt::format(
      "POST /api/clips?name=ok HTTP/1.1\r\nHost: 127.0.0.1\r\n{}Content-Type: text/plain\r\nContent-Length: {}\r\n"
      "Expect: 100-continue\r\n\r\n",
      auth, bvh.size());
  ::send(fd, head.data(), head.size(), MSG_NOSIGNAL);
  EXPECT_EQ(status_line(read_answer(fd)), "HTTP/1.1 100 Continue");
  ::send(fd, bvh.data(), bvh.size(), MSG_NOSIGNAL);
  EXPECT_EQ(status_line(read_answer(fd)), "HTTP/1.1 200 OK");
  ::close(fd);
}

TEST(ServerHttp, ABodyWithoutContentTypeIsNotCutAt8kB) {
  Server f;
  const std::string bvh = sample_bvh();
  ASSERT_GT(bvh.size(), 8 * 1024u);
  const std::string req = fmt::format(
      "POST /api/clips?name=walk HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer {}\r\nContent-Length: {}\r\n"
      "Connection: close\r\n\r\n{}",
      f.server.token(), bvh.size(), bvh);
  const std::string a = send_and_read(f.port, req);
  EXPECT_EQ(status_line(a), "HTTP/1.1 200 OK") << a.substr(0, 400);
}

TEST(ServerHttp, RequestLogEscapesControlBytes) {
  Server f(options_with([](ServerOptions& o) { o.quiet = false; }));
  auto c = f.client();
  ::testing::internal::CaptureStderr();
  auto r = c.Get("/api/%1b]0;owned%07%0aGET%20/forged%20-%3E%20200");
  ASSERT_TRUE(r);
  // The log line is written before the answer: it is there once r is.
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(r->status, 404);
  EXPECT_EQ(log.find('\x1b'), std::string::npos) << log;
  EXPECT_EQ(log.find('\x07'), std::string::npos) << log;
  EXPECT_NE(log.find("/api/\\x1B]0;owned\\x07\\x0AGET /forged -> 200 -> 404"), std::string::npos) << log;
}

// ---------------------------------------------------------------- caps

TEST(ServerCaps, DenseModelUploadIsRefusedFromItsSize) {
  Server f(8 * 1024 * 1024);
  // A file claiming 12,000 rows: five 12,000² matrices would be 5.8 GB.
  std::string latent;
  for (int i = 0; i < 12000; ++i) latent += fmt::format("{}[{},{}]", i ? "," : "", i * 0.001, -i * 0.001);
  const std::string text = R"({"format":"posemap-model","version":1,"gp":{"rows":12000,"features":3,"latent_dim":2,)"
                           R"("latent":[)" + latent + "]}}";
  auto r = f.client().Post("/api/model", text, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  EXPECT_NE(error_of(r).find("12000 rows"), std::string::npos) << r->body;
  EXPECT_NE(error_of(r).find("N x N"), std::string::npos) << r->body;
  auto bad = f.client().Post("/api/model", "{\"gp\": [1, 2", "application/json");
  EXPECT_EQ(bad->status, 400) << bad->body;
}

TEST(ServerCaps, ClipsAreCappedInCountAndMemory) {
  Server f(options_with([](ServerOptions& o) { o.max_clips = 2; }));
  auto c = f.client();
  const std::string bvh = sample_bvh();
  EXPECT_EQ(c.Post("/api/clips?name=a", bvh, "text/plain")->status, 200);
  EXPECT_EQ(c.Post("/api/clips?name=b", bvh, "text/plain")->status, 200);
  EXPECT_EQ(c.Post("/api/clips?name=b", bvh, "text/plain")->status, 200);  // replaces b
  auto third = c.Post("/api/clips?name=c", bvh, "text/plain");
  EXPECT_EQ(third->status, 413) << third->body;
  EXPECT_NE(error_of(third).find("at most 2 clips"), std::string::npos) << third->body;

  Server g(options_with([](ServerOptions& o) { o.max_clip_bytes = 64 * 1024; }));
  auto d = g.client();
  int status = 200;
  for (int i = 0; i < 40 && status == 200; ++i) status = d.Post(fmt::format("/api/clips?name=c{}", i), bvh, "text/plain")->status;
  EXPECT_EQ(status, 413);
}

TEST(ServerCaps, JsonBodiesAreCapped) {
  Server f(8 * 1024 * 1024);
  const std::string big = "{\"labels\": [" + std::string(2 * 1024 * 1024, ' ') + "]}";
  auto r = f.client().Post("/api/query", big, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  EXPECT_NE(error_of(r).find("JSON body"), std::string::npos) << r->body;
}

TEST(ServerCaps, BodiesAtOnceAreCapped) {
  Server f(options_with([](ServerOptions& o) { o.max_body = o.max_bodies = 1024 * 1024; }));
  const std::string auth = "Authorization: Bearer " + f.server.token() + "\r\n";
  // One upload that has sent its head and some of its 900 kB body holds 900 kB.
  const int slow = connect_to(f.port);
  ASSERT_GE(slow, 0);
  const std::string head = "POST /api/clips?name=slow HTTP/1.1\r\nHost: 127.0.0.1\r\n" + auth +
                           "Content-Type: text/plain\r\nContent-Length: 900000\r\n\r\nHIERARCHY\n";
  ::send(slow, head.data(), head.size(), MSG_NOSIGNAL);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // its head is read (ordering, not timing)
  auto r = f.client().Post("/api/clips?name=second", std::string(200000, 'x'), "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503) << r->body;
  EXPECT_EQ(r->get_header_value("Retry-After"), "2");
  ::close(slow);
  // Released when that connection ends.
  int status = 0;
  std::string body;
  for (int i = 0; i < 50 && (status == 0 || status == 503); ++i) {
    if (i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    auto again = f.client().Post("/api/clips?name=second", sample_bvh(), "text/plain");
    if (again) status = again->status, body = again->body;
  }
  EXPECT_EQ(status, 200) << body;
}

TEST(ServerCaps, ConnectionsAreCapped) {
  Server f(options_with([](ServerOptions& o) { o.max_connections = 16; }));
  std::vector<int> held;
  for (int i = 0; i < 16; ++i) {
    held.push_back(connect_to(f.port));
    ASSERT_GE(held.back(), 0);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // all accepted (ordering, not timing)
  const int extra = connect_to(f.port);
  ASSERT_GE(extra, 0);
  const std::string a = read_answer(extra);
  ::close(extra);
  EXPECT_EQ(status_line(a), "HTTP/1.1 503 Service Unavailable") << a;
  for (int fd : held) ::close(fd);
  int status = 0;
  for (int i = 0; i < 50 && status != 200; ++i) {
    if (i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    auto ok = f.client().Get("/api/status");
    if (ok) status = ok->status;
  }
  EXPECT_EQ(status, 200);
}

// ---------------------------------------------------------------- clip names

TEST(ServerClipNames, AnyNameCanBeDeletedAndBadNamesAreRefused) {
  Server f;
  auto clip = motion::sample_clips()[0];
  clip.name = "two\nlines";  // a file name may hold a newline
  f.server.add_clip(clip);
  auto c = f.client();
  auto del = c.Delete("/api/clips/two%0Alines");
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 200) << del->body;
  EXPECT_EQ(json::parse(del->body)["clips"].size(), 0u);
  for (const char* name : {"caf%E9", "a%0Ab", "x%1B%5B2J"}) {
    auto up = c.Post(fmt::format("/api/clips?name={}", name), sample_bvh(), "text/plain");
    EXPECT_EQ(up->status, 400) << name << ": " << up->body;
  }
  EXPECT_EQ(c.Post("/api/clips?name=caf%C3%A9", sample_bvh(), "text/plain")->status, 200);
  EXPECT_EQ(c.Delete("/api/clips/caf%C3%A9")->status, 200);
}

}  // namespace
}  // namespace posemap::app
