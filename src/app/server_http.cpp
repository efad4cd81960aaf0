#include "app/server_http.h"

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without it

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <atomic>
#include <limits>
#include <optional>
#include <regex>
#include <thread>
#include <vector>

#include "app/server_guard.h"
#include "base/error.h"

namespace posemap::app {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using boost::system::error_code;

namespace {

struct Route {
  std::string method;
  std::regex pattern;
  RouteHandler handler;
};

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool has_body_method(const std::string& m) { return m == "POST" || m == "PUT" || m == "PATCH"; }

}  // namespace

std::string decode_path(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size()) {
      const int hi = hex_value(s[i + 1]), lo = hex_value(s[i + 2]);
      if (hi >= 0 && lo >= 0) {
        out += static_cast<char>(hi * 16 + lo);
        i += 2;
        continue;
      }
    }
    out += s[i];
  }
  return out;
}

struct HttpServer::Impl {
  HttpLimits limits;
  ErrorWriter error;
  std::vector<Route> routes;
  HeadCheck head_check;
  AnswerHook answer_hook;
  httplib::Headers default_headers;
  std::atomic<std::size_t> connections{0};
  std::atomic<std::size_t> body_bytes{0};  // reserved by bodies being read or handled
  std::atomic<bool> running{false};
  std::atomic<bool> stopping{false};
  std::unique_ptr<httplib::TaskQueue> workers;
  // Declared after everything a connection touches: destroying the
  // io_context destroys the connections still queued on it.
  asio::io_context io{1};
  tcp::acceptor acceptor{io};
  asio::steady_timer accept_retry{io};

  Impl(HttpLimits l, ErrorWriter e)
      : limits(l), error(std::move(e)), workers(new_elastic_task_queue(l.min_workers, l.max_workers)) {}
  ~Impl() { workers->shutdown(); }

  bool reserve_body(std::size_t n) {
    std::size_t cur = body_bytes.load();
    do {
      if (cur + n > limits.max_bodies) return false;
    } while (!body_bytes.compare_exchange_weak(cur, cur + n));
    return true;
  }
  void release_body(std::size_t n) { body_bytes -= n; }

  // Runs the first route that matches (a 404 when none does).
  void route(httplib::Request& req, httplib::Response& res) {
    const std::string method = req.method == "HEAD" ? "GET" : req.method;
    for (const auto& r : routes) {
      if (r.method != method || !std::regex_match(req.path, req.matches, r.pattern)) continue;
      try {
        r.handler(req, res);
        if (res.status == -1) res.status = 200;
      } catch (...) {
        error(res, 500, "internal error");
      }
      return;
    }
    error(res, req.method == "GET" || req.method == "HEAD" || req.method == "POST" || req.method == "DELETE" ? 404 : 405,
          "no such route: " + req.method + " " + req.path.substr(0, 200));
  }

  void accept();
};

namespace {

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(HttpServer::Impl& s, tcp::socket socket) : s_(s), stream_(std::move(socket)) { ++s_.connections; }
  ~Connection() {
    if (reserved_) s_.release_body(reserved_);
    --s_.connections;
  }

  void start() { read_head(); }

 private:
  void read_head() {
    head_.emplace();
    head_->header_limit(static_cast<std::uint32_t>(s_.limits.max_header));
    // The body limit is checked in on_head, with the studio's message (the
    // parser's own default would refuse any body over 1 MB as malformed).
    // Not boost::none: Beast 1.74 compares the length with the optional, and
    // any length is "greater" than none.
    head_->body_limit(std::numeric_limits<std::uint64_t>::max());
    req_ = httplib::Request();
    res_ = httplib::Response();
    // One deadline for the whole head, however slowly its bytes come.
    stream_.expires_after(s_.limits.head_timeout);
    http::async_read_header(stream_, buffer_, *head_,
                            [self = shared_from_this()](error_code ec, std::size_t) { self->on_head(ec); });
  }

  void on_head(error_code ec) {
    if (ec == http::error::header_limit) {
      return refuse(431, "the request's head is over " + std::to_string(s_.limits.max_header) +
                             " bytes (request line and headers; see docs/api.md \"Limits\")");
    }
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == asio::error::operation_aborted ||
        ec == asio::error::connection_reset || ec == asio::error::eof) {
      return close();
    }
    if (ec) return refuse(400, "malformed request (" + ec.message() + ")");
    fill_request();
    auto& h = head_->get();
    const auto length = head_->content_length();
    if (head_->chunked() || h.count(http::field::transfer_encoding)) {
      return refuse(411, "chunked request bodies are not accepted: send the body with a Content-Length (at most " +
                             std::to_string(s_.limits.max_body) + " bytes)");
    }
    if (has_body_method(req_.method) && !length) {
      return refuse(411, req_.method + " needs a Content-Length header (0 for no body)");
    }
    if (length && *length > s_.limits.max_body) {
      return refuse(413, "request body of " + std::to_string(*length) + " bytes is over the limit of " +
                             std::to_string(s_.limits.max_body) + " bytes (posemap serve --max-body)");
    }
    if (s_.head_check && s_.head_check(req_, res_)) {
      // The body (if any) is left unread: the connection cannot go on.
      if (length && *length > 0) res_.set_header("Connection", "close");
      return answer();
    }
    if (!length || *length == 0) return dispatch();
    if (!s_.reserve_body(*length)) {
      res_.set_header("Retry-After", "2");
      return refuse(503, "the studio is busy reading other request bodies (at most " +
                             std::to_string(s_.limits.max_bodies) + " bytes at once): try again shortly");
    }
    reserved_ = *length;
    read_body(*length, beast::iequals(h[http::field::expect], "100-continue"));
  }

  void read_body(std::size_t length, bool send_continue) {
    body_.emplace(std::move(*head_));
    body_->body_limit(s_.limits.max_body);
    // A body must keep a minimum rate after some grace: a trickled upload
    // would hold its reservation for ever.
    const auto grace = std::chrono::seconds(10) + std::chrono::seconds(length / std::max<std::size_t>(1, s_.limits.min_body_rate));
    stream_.expires_after(grace);
    auto read = [self = shared_from_this()] {
      http::async_read(self->stream_, self->buffer_, *self->body_,
                       [self](error_code ec, std::size_t) { self->on_body(ec); });
    };
    if (!send_continue) return read();
    static const std::string cont = "HTTP/1.1 100 Continue\r\n\r\n";
    asio::async_write(stream_, asio::buffer(cont), [self = shared_from_this(), read](error_code ec, std::size_t) {
      if (ec) return self->close();
      read();
    });
  }

  void on_body(error_code ec) {
    if (ec == http::error::body_limit) return refuse(413, "request body over the limit");
    if (ec) return close();
    req_.body = std::move(body_->get().body());
    dispatch();
  }

  void fill_request() {
    const auto& h = head_->get();
    req_.method = std::string(h.method_string());
    req_.version = h.version() == 10 ? "HTTP/1.0" : "HTTP/1.1";
    const std::string target(h.target());
    req_.target = target;
    const auto q = target.find('?');
    req_.path = decode_path(target.substr(0, q));
    if (q != std::string::npos) httplib::detail::parse_query_text(target.substr(q + 1), req_.params);
    for (const auto& f : h) req_.headers.emplace(std::string(f.name_string()), std::string(f.value()));
    error_code ec;
    const auto remote = stream_.socket().remote_endpoint(ec);
    if (!ec) {
      req_.remote_addr = remote.address().to_string();
      req_.remote_port = remote.port();
    }
    keep_alive_ = h.keep_alive();
  }

  // The route runs on a worker; the answer is written from the I/O thread.
  void dispatch() {
    stream_.expires_never();
    s_.workers->enqueue([self = shared_from_this()] {
      self->s_.route(self->req_, self->res_);
      asio::post(self->stream_.get_executor(), [self] { self->answer(); });
    });
  }

  void refuse(int status, const std::string& why) {
    s_.error(res_, status, why);
    res_.set_header("Connection", "close");
    answer();
  }

  void answer() {
    if (reserved_) {
      s_.release_body(reserved_);
      reserved_ = 0;
    }
    if (s_.answer_hook) s_.answer_hook(req_, res_);
    auto out = std::make_shared<http::response<http::string_body>>();
    out->version(11);
    out->result(static_cast<unsigned>(res_.status > 0 ? res_.status : 500));
    bool close_after = !keep_alive_ || s_.stopping;
    for (const auto& [k, v] : s_.default_headers)
      if (!res_.has_header(k.c_str())) out->insert(k, v);
    for (const auto& [k, v] : res_.headers) {
      if (beast::iequals(k, "Connection")) {
        close_after = close_after || beast::iequals(v, "close");
        continue;
      }
      if (beast::iequals(k, "Content-Length") || beast::iequals(k, "Transfer-Encoding")) continue;
      out->insert(k, v);
    }
    out->keep_alive(!close_after);
    const std::size_t size = res_.body.size();
    out->body() = std::move(res_.body);
    if (req_.method == "HEAD") {
      out->body().clear();
      out->content_length(size);
    } else {
      out->prepare_payload();
    }
    stream_.expires_after(s_.limits.write_timeout + std::chrono::seconds(size / (8 * 1024 * 1024)));
    http::async_write(stream_, *out, [self = shared_from_this(), out, close_after](error_code ec, std::size_t) {
      if (ec) return self->close();
      if (close_after) return self->linger();
      self->read_head();
    });
  }

  // After an answer that ends the connection, the client may still be
  // sending a body that was refused: read and drop it for a moment, so
  // closing with unread bytes (a TCP reset) does not destroy the answer.
  void linger() {
    error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.expires_after(std::chrono::seconds(2));
    drain();
  }
  void drain() {
    stream_.async_read_some(asio::buffer(scratch_), [self = shared_from_this()](error_code ec, std::size_t) {
      if (ec) return self->close();
      self->drain();
    });
  }

  void close() {
    error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.close();
  }

  HttpServer::Impl& s_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::empty_body>> head_;
  std::optional<http::request_parser<http::string_body>> body_;
  httplib::Request req_;
  httplib::Response res_;
  std::size_t reserved_ = 0;
  bool keep_alive_ = false;
  std::array<char, 16 * 1024> scratch_{};
};

// A connection over the cap gets a fixed 503 and is closed at once.
void refuse_connection(tcp::socket& socket, std::size_t cap) {
  const std::string body = "{\"error\":\"the studio has " + std::to_string(cap) +
                           " connections open, its limit: try again shortly\",\"status\":503}";
  const std::string answer = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nRetry-After: 2\r\n"
                             "Connection: close\r\nContent-Length: " +
                             std::to_string(body.size()) + "\r\n\r\n" + body;
  error_code ec;
  socket.non_blocking(true, ec);
  asio::write(socket, asio::buffer(answer), ec);
  socket.shutdown(tcp::socket::shutdown_send, ec);
  socket.close(ec);
}

}  // namespace

void HttpServer::Impl::accept() {
  acceptor.async_accept([this](error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted || !acceptor.is_open()) return;
    if (ec) {
      // Out of file descriptors (EMFILE) or the like: wait instead of spinning.
      accept_retry.expires_after(std::chrono::milliseconds(100));
      accept_retry.async_wait([this](error_code e) {
        if (!e) accept();
      });
      return;
    }
    error_code opt;
    socket.set_option(tcp::no_delay(true), opt);  // small answers would wait for a delayed ACK
    if (connections.load() >= limits.max_connections) refuse_connection(socket, limits.max_connections);
    else std::make_shared<Connection>(*this, std::move(socket))->start();
    accept();
  });
}

HttpServer::HttpServer(HttpLimits limits, ErrorWriter error)
    : impl_(std::make_unique<Impl>(limits, std::move(error))) {}

HttpServer::~HttpServer() { stop(); }

void HttpServer::Get(const std::string& p, RouteHandler h) { impl_->routes.push_back({"GET", std::regex(p), std::move(h)}); }
void HttpServer::Post(const std::string& p, RouteHandler h) { impl_->routes.push_back({"POST", std::regex(p), std::move(h)}); }
void HttpServer::Delete(const std::string& p, RouteHandler h) {
  impl_->routes.push_back({"DELETE", std::regex(p), std::move(h)});
}
void HttpServer::Put(const std::string& p, RouteHandler h) { impl_->routes.push_back({"PUT", std::regex(p), std::move(h)}); }
void HttpServer::set_head_check(HeadCheck c) { impl_->head_check = std::move(c); }
void HttpServer::set_answer_hook(AnswerHook h) { impl_->answer_hook = std::move(h); }
void HttpServer::set_default_headers(httplib::Headers h) { impl_->default_headers = std::move(h); }
const HttpLimits& HttpServer::limits() const { return impl_->limits; }
std::size_t HttpServer::open_connections() const { return impl_->connections.load(); }
bool HttpServer::is_running() const { return impl_->running.load(); }

int HttpServer::bind(const std::string& host, int port) {
  auto& a = impl_->acceptor;
  error_code ec;
  const auto address = asio::ip::make_address(host == "localhost" ? "127.0.0.1" : host, ec);
  if (ec) fail("cannot listen on '{}': not an IP address of this machine (use e.g. 127.0.0.1 or ::1)", host);
  const tcp::endpoint ep(address, static_cast<unsigned short>(port));
  a.open(ep.protocol(), ec);
  // SO_REUSEADDR only (no SO_REUSEPORT): a port in use is reported, not shared.
  if (!ec) a.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) a.bind(ep, ec);
  if (!ec) a.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    error_code ignored;
    a.close(ignored);
    if (port == 0) fail("cannot bind {}: {}", host, ec.message());
    fail("cannot listen on {}:{} ({}: in use, or not an address of this machine); try another --port", host, port,
         ec.message());
  }
  return a.local_endpoint().port();
}

void HttpServer::run() {
  if (impl_->stopping) return;
  impl_->accept();
  impl_->running = true;
  impl_->io.run();
  impl_->running = false;
}

void HttpServer::stop() {
  impl_->stopping = true;
  asio::post(impl_->io, [i = impl_.get()] {
    error_code ec;
    i->acceptor.close(ec);
    i->accept_retry.cancel();
  });
  impl_->io.stop();
}

}  // namespace posemap::app
