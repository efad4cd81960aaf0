// The studio's defences that sit in front of every route (issue 14): which
// Host and Origin may talk to it, which Content-Type a JSON route takes, the
// request-body limit for chunked uploads, the security headers of every
// answer, and a worker pool that grows with the open connections so idle or
// trickling sockets cannot starve a normal request.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

// Eigen (included by callers first) before httplib.h: glibc's <resolv.h>,
// which httplib includes, defines a macro _res that breaks Eigen's headers.
#include <httplib.h>

namespace posemap::app {

struct GuardOptions {
  std::string bound_host;                  // the --host the server listens on
  std::vector<std::string> allowed_hosts;  // extra Host names (serve --allow-host)
  std::size_t max_body = 0;                // body limit for chunked uploads too
};

// The name part of a Host header or an Origin's authority ("[::1]:8080" ->
// "::1", "LocalHost:80" -> "localhost"); empty when malformed.
std::string host_name_of(const std::string& authority);

// Empty when the request may go on, otherwise why it may not (answered 403,
// 411 or 415).  `status` receives the status to answer with.
//  - Host: a loopback name, an IP literal (a DNS-rebinding page always sends
//    its own domain name), the bound host, this machine's name or an allowed
//    host.  Checked on every request: it is what keeps a rebinding page from
//    reading GET /api/model/file.
//  - Origin / Sec-Fetch-Site on anything but GET, HEAD and OPTIONS: a browser
//    names the page that sent the request; it must be this server (same
//    Host).  Requests without either header (curl, scripts) pass.
//  - JSON routes (POST /api/query, /api/synth, /api/train...) require
//    Content-Type application/json, which a foreign page cannot send
//    without a CORS preflight this server never grants.
//  - A chunked body (no Content-Length) is refused: httplib would read it
//    past the body limit.
std::string check_request(const httplib::Request& req, const GuardOptions& options, int& status);

// The headers every answer carries: no framing, no MIME sniffing, a content
// security policy that allows the studio's own scripts and styles only.
httplib::Headers security_headers();

// httplib's server with a longer listen queue: the library listens with a
// backlog of 5, so a burst of connections (a page opening, or a flood) had
// new connections' SYNs dropped and retried after 1 s, 3 s, ...
class GuardedHttpServer : public httplib::Server {
 public:
  // Call after bind: listen() again on a listening socket only resizes its queue.
  void widen_backlog();
};

// Serves each connection on a thread of its own, from `min_threads` kept
// warm up to `max_threads`; extra threads end after a few idle seconds.
// httplib's fixed ThreadPool gives every open connection (even an idle
// keep-alive one) a worker until it times out, so 16 idle sockets stalled
// every other request.
httplib::TaskQueue* new_elastic_task_queue(std::size_t min_threads, std::size_t max_threads);

}  // namespace posemap::app
