// The studio server: the routes of docs/api.md on the asynchronous transport
// of server_http.h, one file per resource (server_routes_*.cpp) over the
// state in server_session.h.  Every handler runs inside `guarded`
// (server_params.h), which turns posemap::Error and bad input into a 4xx
// JSON answer and anything else into a 500, so no request can take the
// process down.  What may reach a route at all is decided here, from the
// request's head, before its body is read (head_check).
#include "app/server.h"

#include "app/server_routes.h"  // first: Eigen before httplib

#include <chrono>
#include <cstdio>
#include <thread>

#include "app/server_guard.h"
#include "base/error.h"
#include "base/terminal.h"
#include "motion/samples.h"

namespace posemap::app {

using namespace studio;

namespace {

HttpLimits limits_of(const ServerOptions& o) {
  HttpLimits l;
  l.max_header = o.max_header;
  l.max_body = o.max_body;
  l.max_bodies = std::max(o.max_bodies, o.max_body);
  l.max_connections = o.max_connections;
  return l;
}

// Routes whose body is not JSON (a BVH clip, a model file).
bool takes_text_body(const std::string& path) {
  return path == "/api/clips" || path == "/api/model" || path == "/api/project";
}

}  // namespace

struct StudioServer::Impl {
  Session session;
  const ServerOptions& options;
  const std::string token;
  // After the session: destroyed first, so no route outlives the state it uses.
  HttpServer http;
  int bound_port = -1;
  std::thread listener;

  explicit Impl(ServerOptions o)
      : session(std::move(o)),
        options(session.options),
        token(!options.token ? std::string() : !options.fixed_token.empty() ? options.fixed_token : new_access_token()),
        http(limits_of(options), send_error) {
    routes();
  }

  std::string cookie() const { return token_cookie_name(bound_port); }

  // Host/Origin/Referer/Content-Type (server_guard.cpp), the token, the
  // JSON bodies' cap: answered before a body byte is read.
  bool refuse_head(const httplib::Request& req, httplib::Response& res) {
    GuardOptions g;
    g.bound_host = options.host;
    g.allowed_hosts = options.allowed_hosts;
    g.max_body = options.max_body;
    int status = 0;
    std::string why = check_request(req, g, status);
    const bool api = req.path == "/api" || req.path.starts_with("/api/");
    if (why.empty() && api && !token.empty() && !carries_token(req, token, cookie())) {
      status = 401;
      why = "this studio needs its access token: open the address `posemap serve` printed (" + url_of(true) +
            "...), or send the header Authorization: Bearer TOKEN (or X-Posemap-Token: TOKEN); "
            "`posemap serve --no-token` turns the token off on a machine only you use";
    }
    if (why.empty() && !token.empty() && (req.path == "/" || req.path == "/index.html") &&
        !carries_token(req, token, cookie())) {
      // The page without its token could do nothing: say how to open it.
      res.status = 401;
      res.set_content(
          "<!doctype html><meta charset=utf-8><title>posemap studio: access token needed</title>"
          "<body style=\"font-family:system-ui;background:#15171a;color:#ddd;padding:40px\">"
          "<h1>This studio needs its access token</h1><p>Open the address that <code>posemap serve</code> printed "
          "when it started (<code>" + url_of(true) + "...</code>); the page then keeps the token in a cookie.</p>",
          "text/html; charset=utf-8");
      return true;
    }
    const std::size_t length = req.has_header("Content-Length")
                                   ? std::strtoull(req.get_header_value("Content-Length").c_str(), nullptr, 10)
                                   : 0;
    if (why.empty() && api && !takes_text_body(req.path) && length > options.max_json_body) {
      status = 413;
      why = fmt::format("a JSON body of {} bytes is over the limit of {} bytes for {} (docs/api.md \"Limits\")",
                        length, options.max_json_body, req.path.substr(0, 80));
    }
    if (why.empty()) return false;
    send_error(res, status, why);
    return true;
  }

  std::string url_of(bool cut_token) const {
    const std::string& h = options.host;
    const std::string host = h == "0.0.0.0" ? "127.0.0.1" : (h.find(':') != std::string::npos ? "[" + h + "]" : h);
    std::string u = fmt::format("http://{}:{}/", host, bound_port);
    if (!token.empty()) u += cut_token ? "?token=" : "?token=" + token;
    return u;
  }

  // The cookie after a load with ?token=, and the request log (every
  // client-controlled byte escaped: a path with ESC/BEL once retitled the
  // terminal, an encoded newline forged log lines).
  void on_answer(const httplib::Request& req, httplib::Response& res) {
    if (!token.empty() && token_in_query(req, token)) {
      res.set_header("Set-Cookie", cookie() + "=" + token + "; Path=/; HttpOnly; SameSite=Strict");
    }
    if (options.quiet) return;
    if (res.status >= 400 || (req.method != "GET" && req.method != "HEAD")) {
      const std::string line =
          fmt::format("{} {} -> {}\n", printable(req.method.substr(0, 20)), printable(req.path.substr(0, 300)), res.status);
      std::fputs(line.c_str(), stderr);
    }
  }

  void routes() {
    http.set_default_headers(security_headers());
    http.set_head_check([this](const httplib::Request& req, httplib::Response& res) { return refuse_head(req, res); });
    http.set_answer_hook([this](const httplib::Request& req, httplib::Response& res) { on_answer(req, res); });
    add_status_routes(http, session);
    add_model_routes(http, session);
    add_maps_routes(http, session);
    add_pose_routes(http, session);
    add_query_routes(http, session);
    add_synth_routes(http, session);
    add_clip_routes(http, session);
    add_project_routes(http, session);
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
std::string StudioServer::restore_state(bool with_model) { return impl_->session.restore_state(with_model); }
std::string StudioServer::open_project_text(const std::string& text, const std::string& name) {
  const Project p = project_from_text(text, name);
  if (p.model_text.empty()) fail("{}: the project holds no model (field 'model' is null)", name);
  impl_->session.open_project(p, true);
  std::string out = fmt::format("the model '{}'", p.model_name);
  if (p.session.is_object()) out += fmt::format(", the session ({} keys)", p.session.contains("keys") ? p.session["keys"].size() : 0);
  std::lock_guard lock(impl_->session.state_mutex);
  if (const auto& lm = impl_->session.last_motion) out += fmt::format(" and the motion ({} frames)", lm->doc.value("frames", 0));
  return out;
}
void StudioServer::add_clip(motion::Clip clip) { impl_->session.add_clip(std::move(clip)); }
void StudioServer::add_sample_clips() {
  for (auto& c : builtin_sample_clips()) impl_->session.add_clip(std::move(c));
}

int StudioServer::bind() {
  auto& o = impl_->options;
  if (o.port < 0 || o.port > 65535) fail("--port {} is outside 1..65535", o.port);
  impl_->bound_port = impl_->http.bind(o.host, o.port);
  return impl_->bound_port;
}

void StudioServer::listen() { impl_->http.run(); }

int StudioServer::start() {
  const int p = bind();
  impl_->listener = std::thread([this] { impl_->http.run(); });
  // Wait until the listener accepts (tests connect right away; the socket
  // already listens, so an early connection waits in its queue anyway).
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

std::string StudioServer::url() const { return impl_->url_of(false); }
const std::string& StudioServer::token() const { return impl_->token; }

}  // namespace posemap::app
