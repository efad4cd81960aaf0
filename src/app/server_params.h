// The studio server's request plumbing: errors answered as JSON, the guard
// every handler runs in, and the checks of query parameters and JSON bodies
// shared by the routes (server_routes_*.cpp).
#pragma once

// Eigen before httplib.h: glibc's <resolv.h>, which httplib includes, defines
// a macro _res that breaks Eigen's headers.
#include <Eigen/Core>
#include <httplib.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <functional>
#include <initializer_list>
#include <stdexcept>
#include <string>

#include "maps/pose_maps.h"
#include "maps/query.h"
#include "motion/fk.h"

namespace posemap::app::studio {

using nlohmann::json;

// A request the client got wrong (or a state conflict): answered with `status`.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& m) : std::runtime_error(m), status(s) {}
};

template <typename... Args>
[[noreturn]] void http_fail(int status, fmt::format_string<Args...> f, Args&&... args) {
  throw HttpError(status, fmt::format(f, std::forward<Args>(args)...));
}

void send_json(httplib::Response& res, const json& j, int status = 200);
void send_error(httplib::Response& res, int status, const std::string& message);

using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

// Runs `h`, turning posemap::Error and bad input into a 4xx JSON answer
// ({"error": "..."}) and anything else into a 500, so no request can take
// the process down.
Handler guarded(Handler h);

// ---- query parameters
double parse_number(const std::string& text, const std::string& what);
double param_number(const httplib::Request& req, const char* name);
int param_int(const httplib::Request& req, const char* name, int fallback, int lo, int hi);
std::string param_string(const httplib::Request& req, const char* name, const std::string& fallback);

// ---- JSON bodies
json parse_body(const httplib::Request& req);
// A misspelt field ({"iterationz": 5}) would otherwise be ignored and the
// default used without a word: every body lists the fields it accepts.
void check_fields(const json& body, std::initializer_list<const char*> allowed, const char* route);
int body_int(const json& j, const char* key, int fallback, int lo, int hi);
std::string body_string(const json& j, const char* key, const std::string& fallback);
bool body_bool(const json& j, const char* key, bool fallback);
// "threshold": "p25" | -12.5 | "none" | null (none); absent: the default.
maps::Threshold body_threshold(const json& body);
Eigen::Vector2d latent_point(const json& v, const std::string& what);
// labels[part] from JSON: an integer 0..levels (2^63 must not wrap to L0)
// or a string "L2", "*", ... (maps::parse_label).
int body_label(const json& v, int part, int levels);

// Base pose specs that read no server files (pose:FILE would read any path).
void check_spec_is_local(const std::string& spec, const char* what);

// The defaults of the query, training and synthesis (the CLI's: one
// definition in each layer), served to the page in /api/status.
json defaults_json();
// The studio's one subsample limit (the page's field has the same maximum).
inline constexpr int kMaxEvery = 100;

// ---- answers
double round_to(double v, double scale);
std::string lower(std::string s);
json box_json(const maps::LatentBox& b);
// World positions of one pose, x y z per joint, rounded to 1e-5.
json positions_json(const motion::Skeleton& sk, const double* channels, motion::WorldPose& wp);
// World positions of every row, x y z per joint per frame, rounded to 1e-4.
json frames_positions_json(const motion::Skeleton& sk, const motion::FrameMatrix& frames);

}  // namespace posemap::app::studio
