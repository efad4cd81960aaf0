// The studio server's request plumbing (server_params.h).
#include "app/server_params.h"

#include <charconv>
#include <cmath>
#include <cstdint>

#include "base/error.h"
#include "gp/sgplvm.h"
#include "model/train_plan.h"
#include "motion/encoding.h"
#include "synth/synth.h"

namespace posemap::app::studio {

void send_json(httplib::Response& res, const json& j, int status) {
  res.status = status;
  // Non-finite numbers (a height of −inf far from the data) become null.
  res.set_content(j.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, json{{"error", message}, {"status", status}}, status);
}

Handler guarded(Handler h) {
  return [h = std::move(h)](const httplib::Request& req, httplib::Response& res) {
    try {
      h(req, res);
    } catch (const HttpError& e) {
      send_error(res, e.status, e.what());
    } catch (const Error& e) {
      send_error(res, 400, e.what());
    } catch (const json::exception& e) {
      send_error(res, 400, fmt::format("bad JSON: {}", e.what()));
    } catch (const std::bad_alloc&) {
      send_error(res, 507, "out of memory for this request");
    } catch (const std::exception& e) {
      send_error(res, 500, fmt::format("internal error: {}", e.what()));
    }
  };
}

// ------------------------------------------------------------ query parameters

double parse_number(const std::string& text, const std::string& what) {
  double v = 0;
  const char* b = text.data();
  const char* e = text.data() + text.size();
  if (!text.empty() && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v);
  if (text.empty() || ec != std::errc() || p != e || !std::isfinite(v)) {
    http_fail(400, "{} must be a finite number, got '{}'", what, text.substr(0, 40));
  }
  return v;
}

double param_number(const httplib::Request& req, const char* name) {
  if (!req.has_param(name)) http_fail(400, "missing query parameter '{}'", name);
  return parse_number(req.get_param_value(name), fmt::format("parameter '{}'", name));
}

int param_int(const httplib::Request& req, const char* name, int fallback, int lo, int hi) {
  if (!req.has_param(name)) return fallback;
  const std::string text = req.get_param_value(name);
  long long v = 0;
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || p != text.data() + text.size()) {
    http_fail(400, "parameter '{}' must be an integer, got '{}'", name, text.substr(0, 40));
  }
  if (v < lo || v > hi) http_fail(400, "parameter '{}' = {} is outside {}..{}", name, v, lo, hi);
  return static_cast<int>(v);
}

std::string param_string(const httplib::Request& req, const char* name, const std::string& fallback) {
  return req.has_param(name) ? req.get_param_value(name) : fallback;
}

// ------------------------------------------------------------ JSON bodies

json parse_body(const httplib::Request& req) {
  if (req.body.empty()) return json::object();
  json j;
  try {
    j = json::parse(req.body);
  } catch (const json::parse_error& e) {
    http_fail(400, "malformed JSON body: {}", e.what());
  }
  if (!j.is_object()) http_fail(400, "the JSON body must be an object");
  return j;
}

void check_fields(const json& body, std::initializer_list<const char*> allowed, const char* route) {
  for (const auto& [key, value] : body.items()) {
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known) {
      std::string list;
      for (const char* a : allowed) list += fmt::format("{}{}", list.empty() ? "" : ", ", a);
      http_fail(400, "unknown field '{}' in the body of {} (accepted: {})", key.substr(0, 60), route, list);
    }
  }
}

int body_int(const json& j, const char* key, int fallback, int lo, int hi) {
  if (!j.contains(key) || j[key].is_null()) return fallback;
  const json& v = j[key];
  if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() != std::floor(v.get<double>())) {
    http_fail(400, "'{}' must be an integer", key);
  }
  const double d = v.get<double>();
  if (d < lo || d > hi) http_fail(400, "'{}' = {} is outside {}..{}", key, d, lo, hi);
  return static_cast<int>(d);
}

std::string body_string(const json& j, const char* key, const std::string& fallback) {
  if (!j.contains(key) || j[key].is_null()) return fallback;
  if (!j[key].is_string()) http_fail(400, "'{}' must be a string", key);
  return j[key].get<std::string>();
}

bool body_bool(const json& j, const char* key, bool fallback) {
  if (!j.contains(key) || j[key].is_null()) return fallback;
  if (!j[key].is_boolean()) http_fail(400, "'{}' must be true or false", key);
  return j[key].get<bool>();
}

maps::Threshold body_threshold(const json& body) {
  if (!body.contains("threshold")) return maps::parse_threshold(maps::kDefaultThreshold);
  const json& t = body["threshold"];
  if (t.is_null()) return maps::Threshold{};
  if (t.is_string()) return maps::parse_threshold(t.get<std::string>());
  if (t.is_number() && std::isfinite(t.get<double>())) {
    maps::Threshold th;
    th.kind = maps::Threshold::Kind::Absolute;
    th.value = t.get<double>();
    return th;
  }
  http_fail(400, "'threshold' must be a height, a percentile string like \"p25\", \"none\" or null");
}

Eigen::Vector2d latent_point(const json& v, const std::string& what) {
  if (!v.is_array() || v.size() != 2) http_fail(400, "{} must be [x, y]", what);
  Eigen::Vector2d x;
  for (int i = 0; i < 2; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) http_fail(400, "{} must hold two finite numbers", what);
    x[i] = v[i].get<double>();
  }
  return x;
}

int body_label(const json& v, int part, int levels) {
  if (v.is_string()) {
    const std::optional<int> l = maps::parse_label(v.get<std::string>());
    if (!l) http_fail(400, "labels[{}] = {} is not a label (L0 = any, L1 = very different .. L{} = very similar)", part,
                      v.dump(), levels);
    if (*l > levels) http_fail(400, "labels[{}] = {} is outside L0..L{}", part, *l, levels);
    return *l;
  }
  if (!v.is_number_integer()) http_fail(400, "labels[{}] must be an integer 0..{} or a string like \"L2\"", part, levels);
  const bool huge = v.is_number_unsigned() && v.get<std::uint64_t>() > static_cast<std::uint64_t>(levels);
  const long long n = huge ? -1 : v.get<long long>();
  if (n < 0 || n > levels) http_fail(400, "labels[{}] = {} is outside L0..L{}", part, v.dump(), levels);
  return static_cast<int>(n);
}

void check_spec_is_local(const std::string& spec, const char* what) {
  if (spec.rfind("pose:", 0) == 0) {
    http_fail(400, "{} '{}': pose:FILE specs read files on the server and are not accepted over HTTP; "
                   "use frame:CLIP:INDEX, rest, mean or a latent point", what, spec.substr(0, 80));
  }
}

json defaults_json() {
  json j{{"levels", maps::kDefaultLevels}, {"grid", maps::kDefaultGrid},
         {"base", std::string(maps::kDefaultBase)}, {"threshold", std::string(maps::kDefaultThreshold)},
         {"normalize", std::string(maps::kDefaultNormalization)}, {"nearest", true}};
  j["train"] = {{"iterations", model::kDefaultIterations},
                {"encoding", motion::encoding_name(model::kDefaultEncoding)},
                {"back_constraints", model::kDefaultBackConstraints},
                {"every", 1},
                {"optimizer", gp::optimizer_name(gp::OptimizerKind::Auto)},
                {"dynamics", "none"}};
  j["synth"] = {{"source", synth::source_name(synth::kDefaultSource)},
                {"path", synth::path_kind_name(synth::kDefaultPath)},
                {"tempo", synth::kDefaultTempoData ? "data" : "fixed"},
                {"frames_per_segment", synth::kDefaultFramesPerSegment},
                {"blend", synth::kDefaultBlendSeconds},
                {"continue_seconds", synth::kDefaultContinueSeconds},
                {"foot_lock", true}};
  return j;
}

// ------------------------------------------------------------ answers

double round_to(double v, double scale) { return std::isfinite(v) ? std::round(v * scale) / scale : v; }

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

json box_json(const maps::LatentBox& b) { return json{{"x0", b.x0}, {"x1", b.x1}, {"y0", b.y0}, {"y1", b.y1}}; }

json positions_json(const motion::Skeleton& sk, const double* channels, motion::WorldPose& wp) {
  motion::forward_kinematics(sk, channels, wp);
  json out = json::array();
  for (const auto& p : wp.position) {
    out.push_back(round_to(p.x(), 1e5));
    out.push_back(round_to(p.y(), 1e5));
    out.push_back(round_to(p.z(), 1e5));
  }
  return out;
}

json frames_positions_json(const motion::Skeleton& sk, const motion::FrameMatrix& frames) {
  json positions = json::array();
  motion::WorldPose wp;
  for (Eigen::Index f = 0; f < frames.rows(); ++f) {
    motion::forward_kinematics(sk, frames.row(f).data(), wp);
    for (const auto& p : wp.position) {
      positions.push_back(round_to(p.x(), 1e4));
      positions.push_back(round_to(p.y(), 1e4));
      positions.push_back(round_to(p.z(), 1e4));
    }
  }
  return positions;
}

}  // namespace posemap::app::studio
