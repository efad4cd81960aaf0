#include "app/server_guard.h"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace posemap::app {

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool is_ip_literal(const std::string& name) {
  unsigned char buf[16];
  return ::inet_pton(AF_INET, name.c_str(), buf) == 1 || ::inet_pton(AF_INET6, name.c_str(), buf) == 1;
}

std::string machine_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return {};
  return lower(buf);
}

bool host_allowed(const std::string& name, const GuardOptions& o) {
  if (name.empty()) return false;
  if (name == "localhost" || name.ends_with(".localhost") || is_ip_literal(name)) return true;
  if (name == lower(o.bound_host)) return true;
  static const std::string self = machine_name();
  if (!self.empty() && name == self) return true;
  return std::any_of(o.allowed_hosts.begin(), o.allowed_hosts.end(),
                     [&](const std::string& h) { return lower(h) == name; });
}

// Routes whose body is not JSON (a BVH clip, a model file); every other POST
// under /api takes JSON.
bool takes_text_body(const std::string& path) { return path == "/api/clips" || path == "/api/model"; }

// At most this many characters of a client's header in a message.
std::string cut(const std::string& s) { return s.size() > 80 ? s.substr(0, 80) + "..." : s; }

}  // namespace

std::string host_name_of(const std::string& authority) {
  std::string a = lower(authority);
  if (a.empty()) return {};
  if (a.front() == '[') {
    auto close = a.find(']');
    if (close == std::string::npos) return {};
    std::string rest = a.substr(close + 1);
    if (!rest.empty() && (rest.front() != ':' || rest.find_first_not_of("0123456789", 1) != std::string::npos))
      return {};
    return a.substr(1, close - 1);
  }
  auto colon = a.find(':');
  if (colon != std::string::npos) {
    if (a.find_first_not_of("0123456789", colon + 1) != std::string::npos) return {};
    a.resize(colon);
  }
  if (a.find_first_of("/@ \t") != std::string::npos) return {};
  return a;
}

std::string check_request(const httplib::Request& req, const GuardOptions& o, int& status) {
  status = 403;
  if (req.has_header("Host")) {
    const std::string host = req.get_header_value("Host");
    if (!host_allowed(host_name_of(host), o)) {
      return "Host '" + cut(host) +
             "' is not this studio's address (open it as http://localhost:PORT/ or by IP address; "
             "`posemap serve --allow-host NAME` admits another name)";
    }
  }
  const bool changes_state = req.method != "GET" && req.method != "HEAD" && req.method != "OPTIONS";
  if (changes_state) {
    if (req.has_header("Origin")) {
      const std::string origin = req.get_header_value("Origin");
      const auto sep = origin.find("://");
      const std::string authority = sep == std::string::npos ? std::string() : lower(origin.substr(sep + 3));
      const bool same = req.has_header("Host") ? authority == lower(req.get_header_value("Host"))
                                               : host_allowed(host_name_of(authority), o);
      if (!same) return "requests from other web pages (Origin '" + cut(origin) + "') may not change the studio";
    }
    if (req.has_header("Sec-Fetch-Site")) {
      const std::string site = lower(req.get_header_value("Sec-Fetch-Site"));
      if (site != "same-origin" && site != "none") {
        return "requests from other web pages (Sec-Fetch-Site " + cut(site) + ") may not change the studio";
      }
    }
  }
  const bool has_body = req.has_header("Transfer-Encoding") ||
                        (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0");
  if (req.has_header("Transfer-Encoding")) {
    // httplib applies the body limit to Content-Length only; a chunked body
    // would be read whole into memory first.
    status = 411;
    return "chunked request bodies are not accepted: send the body with a Content-Length (at most " +
           std::to_string(o.max_body) + " bytes)";
  }
  if (changes_state && req.path.starts_with("/api/") && !takes_text_body(req.path) &&
      (has_body || req.has_header("Content-Type"))) {
    const std::string type = lower(req.get_header_value("Content-Type"));
    const std::string base = type.substr(0, type.find(';'));
    if (base.find("application/json") == std::string::npos) {
      status = 415;
      return req.method + " " + cut(req.path) + " takes a JSON body with Content-Type application/json, not '" +
             cut(type) + "'";
    }
  }
  return {};
}

httplib::Headers security_headers() {
  return {
      {"X-Frame-Options", "DENY"},
      {"X-Content-Type-Options", "nosniff"},
      {"Referrer-Policy", "no-referrer"},
      {"Cross-Origin-Resource-Policy", "same-origin"},
      // The page: its own module script and style sheet, inline style
      // attributes (colour swatches), data:/blob: images (canvas), fetches to
      // this server (and of data:/blob: URLs, which reach no one).
      {"Content-Security-Policy",
       "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
       "connect-src 'self' data: blob:; object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"},
  };
}

void GuardedHttpServer::widen_backlog() {
  const socket_t s = svr_sock_;
  if (s != INVALID_SOCKET) ::listen(s, SOMAXCONN);
}

namespace {

class ElasticTaskQueue : public httplib::TaskQueue {
 public:
  ElasticTaskQueue(std::size_t min_threads, std::size_t max_threads)
      : min_(std::max<std::size_t>(1, min_threads)), max_(std::max(min_, max_threads)) {
    std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < min_; ++i) spawn();
  }
  ~ElasticTaskQueue() override { shutdown(); }

  void enqueue(std::function<void()> fn) override {
    {
      std::lock_guard lock(mutex_);
      jobs_.push_back(std::move(fn));
      // One thread per waiting job while there is room: a connection holds
      // its thread until it closes.
      if (idle_ < jobs_.size() && live_ < max_) spawn();
    }
    cond_.notify_one();
  }

  void shutdown() override {
    std::unique_lock lock(mutex_);
    shutdown_ = true;
    cond_.notify_all();
    done_.wait(lock, [&] { return live_ == 0; });
  }

 private:
  // Detached: a thread that ends on its own leaves nothing to join;
  // shutdown() waits for the count of live threads to reach zero.
  void spawn() {
    ++live_;
    std::thread([this] { work(); }).detach();
  }

  void work() {
    std::unique_lock lock(mutex_);
    for (;;) {
      ++idle_;
      const bool got = cond_.wait_for(lock, std::chrono::seconds(10), [&] { return !jobs_.empty() || shutdown_; });
      --idle_;
      if (jobs_.empty()) {
        if (shutdown_) break;
        if (!got && live_ > min_) break;  // an extra thread idle for 10 s ends
        continue;
      }
      auto fn = std::move(jobs_.front());
      jobs_.pop_front();
      lock.unlock();
      fn();
      lock.lock();
    }
    --live_;
    // Notified under the lock: shutdown() may destroy the queue right after.
    done_.notify_all();
  }

  const std::size_t min_, max_;
  std::mutex mutex_;
  std::condition_variable cond_, done_;
  std::deque<std::function<void()>> jobs_;
  std::size_t idle_ = 0;
  std::size_t live_ = 0;
  bool shutdown_ = false;
};

}  // namespace

httplib::TaskQueue* new_elastic_task_queue(std::size_t min_threads, std::size_t max_threads) {
  return new ElasticTaskQueue(min_threads, max_threads);
}

}  // namespace posemap::app
