#include "app/server_guard.h"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <random>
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

// Routes whose body is an uploaded file (a BVH clip, a model, a project),
// of any Content-Type; every other POST under /api takes JSON.
bool takes_text_body(const std::string& path) {
  return path == "/api/clips" || path == "/api/model" || path == "/api/project";
}

// At most this many characters of a client's header in a message.
std::string cut(const std::string& s) { return s.size() > 80 ? s.substr(0, 80) + "..." : s; }

}  // namespace

// Whether a URL's (Origin's, Referer's) scheme://authority is the Host this
// request was sent to.
static bool same_site_as(const std::string& url, const httplib::Request& req, const GuardOptions& o) {
  const auto sep = url.find("://");
  if (sep == std::string::npos) return false;
  std::string authority = lower(url.substr(sep + 3));
  authority = authority.substr(0, authority.find_first_of("/?#"));
  return req.has_header("Host") ? authority == lower(req.get_header_value("Host"))
                                : host_allowed(host_name_of(authority), o);
}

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
  const bool api = req.path == "/api" || req.path.starts_with("/api/");
  if (changes_state || api) {
    const char* what = changes_state ? "may not change the studio" : "may not use the studio's API";
    if (req.has_header("Origin")) {
      const std::string origin = req.get_header_value("Origin");
      if (!same_site_as(origin, req, o)) return "requests from other web pages (Origin '" + cut(origin) + "') " + what;
    } else if (changes_state && req.has_header("Referer")) {
      // A form or an old browser may send only a Referer; it must be this studio.
      const std::string referer = req.get_header_value("Referer");
      if (!same_site_as(referer, req, o)) return "requests from other web pages (Referer '" + cut(referer) + "') " + what;
    }
    if (req.has_header("Sec-Fetch-Site")) {
      const std::string site = lower(req.get_header_value("Sec-Fetch-Site"));
      if (site != "same-origin" && site != "none") {
        return "requests from other web pages (Sec-Fetch-Site " + cut(site) + ") " + what;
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

std::string new_access_token() {
  unsigned char bytes[24] = {};
  bool got = false;
  if (FILE* f = std::fopen("/dev/urandom", "rb")) {
    got = std::fread(bytes, 1, sizeof bytes, f) == sizeof bytes;
    std::fclose(f);
  }
  if (!got) {
    std::random_device rd;
    for (auto& b : bytes) b = static_cast<unsigned char>(rd());
  }
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned char b : bytes) {
    out += hex[b >> 4];
    out += hex[b & 15];
  }
  return out;
}

std::string token_cookie_name(int port) { return "posemap_token_" + std::to_string(port); }

namespace {

bool same_secret(const std::string& a, const std::string& b) {
  if (a.size() != b.size() || a.empty()) return false;
  unsigned char diff = 0;  // no early exit: the time does not tell how much matched
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

}  // namespace

bool token_in_query(const httplib::Request& req, const std::string& token) {
  return req.has_param("token") && same_secret(req.get_param_value("token"), token);
}

bool carries_token(const httplib::Request& req, const std::string& token, const std::string& cookie) {
  if (token_in_query(req, token)) return true;
  const std::string auth = req.get_header_value("Authorization");
  if (auth.size() > 7 && lower(auth.substr(0, 7)) == "bearer " && same_secret(trim(auth.substr(7)), token)) return true;
  if (same_secret(trim(req.get_header_value("X-Posemap-Token")), token)) return true;
  const auto n = req.get_header_value_count("Cookie");
  for (std::size_t k = 0; k < n; ++k) {
    const std::string all = req.get_header_value("Cookie", k);
    for (std::size_t pos = 0; pos <= all.size();) {
      const auto end = std::min(all.find(';', pos), all.size());
      const std::string pair = trim(all.substr(pos, end - pos));
      const auto eq = pair.find('=');
      if (eq != std::string::npos && pair.substr(0, eq) == cookie && same_secret(pair.substr(eq + 1), token)) return true;
      pos = end + 1;
    }
  }
  return false;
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
