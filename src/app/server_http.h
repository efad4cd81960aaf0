// The studio's HTTP/1.1 transport: an asynchronous server
// on Boost.Beast/Asio.  One I/O thread holds every connection, so an idle or
// trickling socket costs a file descriptor and a few kB, not a thread (the
// packaged cpp-httplib 0.11.4 gave each connection a thread, and honoured
// multi-part Range headers: 1.2 kB of request for 622 MB of answer).
// Requests whose head is read are checked before any body byte is read;
// routes run on an elastic worker pool, so a long map computation never
// blocks the sockets.  Routes keep cpp-httplib's Request/Response types
// (the library stays only as those types and the tests' client).
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

// Eigen (included by callers first) before httplib.h: glibc's <resolv.h>,
// which httplib includes, defines a macro _res that breaks Eigen's headers.
#include <httplib.h>

namespace posemap::app {

// Every cap of the transport; each refusal is a JSON error with the status
// named here (docs/api.md "Limits").
struct HttpLimits {
  std::size_t max_header = 32 * 1024;            // request line + headers: 431
  std::size_t max_body = 64 * 1024 * 1024;       // one body: 413 before it is read
  std::size_t max_bodies = 256 * 1024 * 1024;    // bodies being read or handled at once: 503
  std::size_t max_connections = 4096;            // open connections: 503, then closed
  std::chrono::seconds head_timeout{20};         // a request's head (or a keep-alive wait): closed
  std::size_t min_body_rate = 256 * 1024;        // bytes/s a body must keep (after 10 s of grace): closed
  std::chrono::seconds write_timeout{60};        // an answer not taken by the client: closed
  std::size_t min_workers = 4, max_workers = 64;  // route handlers running at once
};

using RouteHandler = std::function<void(const httplib::Request&, httplib::Response&)>;
// Called once a request's head is read, before its body: true when it has
// answered in `res` (the body is then not read and the connection closes).
using HeadCheck = std::function<bool(const httplib::Request&, httplib::Response&)>;
// Called on every answer before it is sent (headers to add, the log).
using AnswerHook = std::function<void(const httplib::Request&, httplib::Response&)>;
// Fills `res` with an error answer (the studio's JSON {"error", "status"}).
using ErrorWriter = std::function<void(httplib::Response&, int status, const std::string& message)>;

class HttpServer {
 public:
  HttpServer(HttpLimits limits, ErrorWriter error);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Routes match the whole decoded path (std::regex, first match wins; HEAD
  // takes the GET routes); req.matches holds the groups.
  void Get(const std::string& pattern, RouteHandler h);
  void Post(const std::string& pattern, RouteHandler h);
  void Delete(const std::string& pattern, RouteHandler h);
  void Put(const std::string& pattern, RouteHandler h);
  void set_head_check(HeadCheck check);
  void set_answer_hook(AnswerHook hook);
  void set_default_headers(httplib::Headers headers);

  // Binds and listens; returns the port (an ephemeral one for port 0).
  // Throws posemap::Error when it cannot.
  int bind(const std::string& host, int port);
  // Serves until stop(); call bind() first.
  void run();
  void stop();  // thread-safe
  bool is_running() const;

  const HttpLimits& limits() const;
  std::size_t open_connections() const;

  struct Impl;  // server_http.cpp (named there by the connections)

 private:
  std::unique_ptr<Impl> impl_;
};

// Decodes %XX in a request path ("+" stays "+").
std::string decode_path(const std::string& s);

}  // namespace posemap::app
