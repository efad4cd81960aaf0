// The studio's defences that sit in front of every route (issues 14, 25):
// which Host, Origin and Referer may talk to it, the access token, which
// Content-Type a JSON route takes, the security headers of every answer, and
// the worker pool the routes run on.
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
//  - Origin / Sec-Fetch-Site on anything but GET, HEAD and OPTIONS, and on
//    every GET of the API (maps and grids cost seconds of CPU): a browser
//    names the page that sent the request; it must be this server (same
//    Host).  Without Origin a state change's Referer, when sent, must be
//    this server too.  Requests without these headers (curl, scripts) pass.
//  - JSON routes (POST /api/query, /api/synth, /api/train...) require
//    Content-Type application/json, which a foreign page cannot send
//    without a CORS preflight this server never grants.
//  - A chunked body (no Content-Length) is refused: httplib would read it
//    past the body limit.
std::string check_request(const httplib::Request& req, const GuardOptions& options, int& status);

// The per-run access token: 48 hex digits from
// /dev/urandom (std::random_device when that cannot be read).
std::string new_access_token();
// The cookie that keeps the token after the first load; its name holds the
// port, as cookies are shared by every port of a host.
std::string token_cookie_name(int port);
// Whether the request carries `token`: Authorization: Bearer, X-Posemap-Token,
// the cookie or ?token= (compared in constant time).
bool carries_token(const httplib::Request& req, const std::string& token, const std::string& cookie);
// Whether ?token= of the request is `token` (then the answer sets the cookie).
bool token_in_query(const httplib::Request& req, const std::string& token);

// The headers every answer carries: no framing, no MIME sniffing, a content
// security policy that allows the studio's own scripts and styles only.
httplib::Headers security_headers();

// Runs the route handlers of the transport (server_http.h), from
// `min_threads` kept warm up to `max_threads` (then queued); extra threads
// end after a few idle seconds.
httplib::TaskQueue* new_elastic_task_queue(std::size_t min_threads, std::size_t max_threads);

}  // namespace posemap::app
