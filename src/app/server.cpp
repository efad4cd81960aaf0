// The studio server: the routes of docs/api.md on cpp-httplib, one file per
// resource (server_routes_*.cpp) over the state in server_session.h.  Every
// handler runs inside `guarded` (server_params.h), which turns posemap::Error
// and bad input into a 4xx JSON answer and anything else into a 500, so no
// request can take the process down.
#include "app/server.h"

#include "app/server_routes.h"  // first: Eigen before httplib

#include <chrono>
#include <cstdio>
#include <thread>

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include "app/server_guard.h"
#include "base/error.h"
#include "motion/samples.h"

namespace posemap::app {

using namespace studio;

struct StudioServer::Impl {
  GuardedHttpServer http;
  Session session;
  const ServerOptions& options;
  int bound_port = -1;
  std::thread listener;

  explicit Impl(ServerOptions o) : session(std::move(o)), options(session.options) { routes(); }

  // ------------------------------------------------------ guard (issue 14)
  // Worker threads, timeouts and limits against idle sockets and big bodies;
  // the Host/Origin/Content-Type checks are in server_guard.cpp.
  void configure_guard() {
    http.new_task_queue = [] { return new_elastic_task_queue(8, 1024); };
    http.set_payload_max_length(options.max_body);
    // A request's bytes arrive together on a working connection; a client
    // that stops sending for 2 s is dropped (httplib's default is 5 s).
    http.set_read_timeout(2, 0);
    http.set_write_timeout(10, 0);
    http.set_default_headers(security_headers());
  }

  bool refuse_request(const httplib::Request& req, httplib::Response& res) {
    GuardOptions g;
    g.bound_host = options.host;
    g.allowed_hosts = options.allowed_hosts;
    g.max_body = options.max_body;
    int status = 0;
    const std::string why = check_request(req, g, status);
    if (why.empty()) return false;
    // The body (if any) is left unread: close the connection rather than
    // parse it as the next request.
    res.set_header("Connection", "close");
    send_error(res, status, why);
    return true;
  }

  // Connections, errors and the request log.
  void configure_http() {
    // A page keeps a few connections open and sends many small requests
    // (one per hover): httplib's default of 5 requests per connection would
    // make it reconnect all the time.
    http.set_keep_alive_max_count(100000);
    http.set_keep_alive_timeout(5);
    // Browsers accept brotli, which Debian's httplib runs at its slowest
    // quality (1.3 s for a 300 kB maps answer); on a local connection the
    // bytes cost far less, so responses go uncompressed.  The Request is the
    // server's own non-const object; only the header map is touched.
    // TCP_NODELAY (inherited by accepted sockets): without it small answers
    // wait ~40 ms for a delayed ACK.  SO_REUSEADDR only, not httplib's default
    // SO_REUSEPORT, so a port already in use is reported instead of shared.
    http.set_socket_options([](socket_t sock) {
      int yes = 1;
      ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
      ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof(yes));
    });
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (refuse_request(req, res)) return httplib::Server::HandlerResponse::Handled;
      const_cast<httplib::Request&>(req).headers.erase("Accept-Encoding");
      return httplib::Server::HandlerResponse::Unhandled;
    });
    http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
      send_error(res, 500, "internal error");
    });
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      if (res.status == 413) send_error(res, 413, "request body too large");
      else if (res.status == 400) send_error(res, 400, "malformed request");
      else if (res.status == 404) send_error(res, 404, fmt::format("no such route: {} {}", req.method, req.path));
      else send_error(res, res.status, "request failed");
    });
    if (!options.quiet) {
      http.set_logger([](const httplib::Request& req, const httplib::Response& res) {
        if (res.status >= 400 || (req.method != "GET" && req.method != "HEAD")) {
          std::fprintf(stderr, "%s %s -> %d\n", req.method.c_str(), req.path.c_str(), res.status);
        }
      });
    }
  }

  void routes() {
    configure_guard();
    configure_http();
    add_status_routes(http, session);
    add_model_routes(http, session);
    add_maps_routes(http, session);
    add_pose_routes(http, session);
    add_query_routes(http, session);
    add_synth_routes(http, session);
    add_clip_routes(http, session);
    add_static_routes(http);  // the catch-alls last
  }
};

// ------------------------------------------------------------ samples

// The paper's three clips, generated in memory (no files needed at run time).
std::vector<motion::Clip> builtin_sample_clips() { return motion::sample_clips(); }

// ------------------------------------------------------------ public API

StudioServer::StudioServer(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}

StudioServer::~StudioServer() { stop(); }

void StudioServer::set_model(model::PoseModel model, std::string name) { impl_->session.set_model(std::move(model), std::move(name)); }
void StudioServer::add_clip(motion::Clip clip) { impl_->session.add_clip(std::move(clip)); }
void StudioServer::add_sample_clips() {
  for (auto& c : builtin_sample_clips()) impl_->session.add_clip(std::move(c));
}

int StudioServer::bind() {
  auto& o = impl_->options;
  if (o.port == 0) {
    impl_->bound_port = impl_->http.bind_to_any_port(o.host);
    if (impl_->bound_port < 0) fail("cannot bind {}: no free port", o.host);
  } else {
    if (o.port < 1 || o.port > 65535) fail("--port {} is outside 1..65535", o.port);
    if (!impl_->http.bind_to_port(o.host, o.port)) {
      fail("cannot listen on {}:{} (in use, or not an address of this machine); try another --port", o.host, o.port);
    }
    impl_->bound_port = o.port;
  }
  impl_->http.widen_backlog();
  return impl_->bound_port;
}

void StudioServer::listen() { impl_->http.listen_after_bind(); }

int StudioServer::start() {
  const int p = bind();
  impl_->listener = std::thread([this] { impl_->http.listen_after_bind(); });
  // Wait until the listener accepts (tests connect right away).
  for (int i = 0; i < 500 && !impl_->http.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  return p;
}

void StudioServer::stop() {
  if (!impl_) return;
  impl_->session.stop_job();
  impl_->http.stop();
  if (impl_->listener.joinable()) impl_->listener.join();
}

int StudioServer::port() const { return impl_->bound_port; }

std::size_t StudioServer::cached_grids() const {
  auto m = impl_->session.current();
  return m ? m->cached_grids() : 0;
}

std::string StudioServer::url() const {
  const std::string& h = impl_->options.host;
  const std::string host = h == "0.0.0.0" ? "127.0.0.1" : (h.find(':') != std::string::npos ? "[" + h + "]" : h);
  return fmt::format("http://{}:{}/", host, impl_->bound_port);
}

}  // namespace posemap::app
