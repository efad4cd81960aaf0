// The studio server: routes of docs/api.md on cpp-httplib.  Every handler
// runs inside `guarded`, which turns posemap::Error and bad input into a 4xx
// JSON answer ({"error": "..."}) and anything else into a 500, so no request
// can take the process down.
#include "app/server.h"

#include <httplib.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <list>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include "app/server_guard.h"
#include "app/web_assets.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "base/image.h"
#include "gp/sgplvm.h"
#include "gp/train_estimate.h"
#include "maps/latent_picture.h"
#include "maps/parts.h"
#include "maps/pictures.h"
#include "maps/pose_maps.h"
#include "maps/query.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "motion/fk.h"
#include "motion/samples.h"
#include "synth/synth.h"

namespace posemap::app {

using nlohmann::json;

namespace {

// ---------------------------------------------------------------- errors

// A request the client got wrong (or a state conflict): answered with `status`.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& m) : std::runtime_error(m), status(s) {}
};

template <typename... Args>
[[noreturn]] void http_fail(int status, fmt::format_string<Args...> f, Args&&... args) {
  throw HttpError(status, fmt::format(f, std::forward<Args>(args)...));
}

void send_json(httplib::Response& res, const json& j, int status = 200) {
  res.status = status;
  // Non-finite numbers (a height of −inf far from the data) become null.
  res.set_content(j.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, json{{"error", message}, {"status", status}}, status);
}

using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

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

// ------------------------------------------------------------ input checks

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

// A misspelt field ({"iterationz": 5}) would otherwise be ignored and the
// default used without a word: every body lists the fields it accepts.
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

// The query defaults (maps/query.h), shared by the CLI, this API and the page.
json query_defaults_json() {
  return json{{"levels", maps::kDefaultLevels}, {"grid", maps::kDefaultGrid},
              {"base", std::string(maps::kDefaultBase)}, {"threshold", std::string(maps::kDefaultThreshold)},
              {"normalize", std::string(maps::kDefaultNormalization)}, {"nearest", true}};
}

// The studio's one subsample limit (the page's field has the same maximum).
constexpr int kMaxEvery = 100;

// "threshold": "p25" | -12.5 | "none" | null (none); absent: the default.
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

Eigen::Vector2d latent_point(const json& v, const std::string& what) {
  if (!v.is_array() || v.size() != 2) http_fail(400, "{} must be [x, y]", what);
  Eigen::Vector2d x;
  for (int i = 0; i < 2; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) http_fail(400, "{} must hold two finite numbers", what);
    x[i] = v[i].get<double>();
  }
  return x;
}

// Base pose specs that read no server files (pose:FILE would read any path).
void check_spec_is_local(const std::string& spec, const char* what) {
  if (spec.rfind("pose:", 0) == 0) {
    http_fail(400, "{} '{}': pose:FILE specs read files on the server and are not accepted over HTTP; "
                   "use frame:CLIP:INDEX, rest, mean or a latent point", what, spec.substr(0, 80));
  }
}

// An integer label 0..levels from JSON; 2^63 must not wrap to L0.
int label_number(const json& v, int part, int levels) {
  const bool huge = v.is_number_unsigned() && v.get<std::uint64_t>() > static_cast<std::uint64_t>(levels);
  const long long n = huge ? -1 : v.get<long long>();
  if (n < 0 || n > levels) http_fail(400, "labels[{}] = {} is outside L0..L{}", part, v.dump(), levels);
  return static_cast<int>(n);
}

double round_to(double v, double scale) { return std::isfinite(v) ? std::round(v * scale) / scale : v; }

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// ------------------------------------------------------------ model files
// The API moves model files as request and response bodies.

std::string model_to_text(const model::PoseModel& model) { return model.to_text(); }

model::PoseModel model_from_text(const std::string& text) { return model::PoseModel::from_text(text, "uploaded model"); }

// ------------------------------------------------------------- the model

constexpr std::size_t kMaxSynthFrames = 20000;
// Grid pose sets kept per model (least recently used dropped): one at
// G = 512 is G² poses, a few hundred MB; without a bound sweeping G took the
// server from 0.4 to 3 GB.
constexpr std::size_t kGridCacheEntries = 3;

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

json box_json(const maps::LatentBox& b) { return json{{"x0", b.x0}, {"x1", b.x1}, {"y0", b.y0}, {"y1", b.y1}}; }

struct ModelState {
  model::PoseModel model;
  std::string name;
  maps::Parts parts;
  maps::LatentBox box;
  json summary;
  std::vector<double> point_heights;

  std::mutex cache_mutex;  // guards the caches below (held while computing them)
  std::list<std::pair<int, std::shared_ptr<const maps::GridPoses>>> grid_poses;  // newest first
  std::list<std::pair<std::string, std::shared_ptr<const maps::PoseMaps>>> maps_cache;  // newest first

  ModelState(model::PoseModel m, std::string n) : model(std::move(m)), name(std::move(n)) {
    if (model.latent_dim() != 2) fail("the studio shows 2-D latent spaces; this model has q = {}", model.latent_dim());
    const auto& sk = model.skeleton();
    parts = model.has_motion() ? maps::model_parts(model) : maps::assign_parts(sk);
    box = maps::latent_box(model, 0.0);
    const Eigen::MatrixXd& X = model.latent();
    const Eigen::VectorXd h = model.height(X);
    point_heights.assign(h.data(), h.data() + h.size());
    // The ground: the lowest joint over the reconstructed training poses.
    const motion::FrameMatrix rows = model.pose_channels(X);
    motion::WorldPose wp;
    double ground = std::numeric_limits<double>::infinity();
    double top = -std::numeric_limits<double>::infinity();
    for (Eigen::Index r = 0; r < rows.rows(); ++r) {
      motion::forward_kinematics(sk, rows.row(r).data(), wp);
      for (const auto& p : wp.position) {
        ground = std::min(ground, p.y());
        top = std::max(top, p.y());
      }
    }
    if (!std::isfinite(ground) || !std::isfinite(top)) ground = top = 0;
    json joints = json::array(), parents = json::array(), part_of = json::array(), ends = json::array();
    for (std::size_t j = 0; j < sk.joints.size(); ++j) {
      joints.push_back(sk.joints[j].name);
      parents.push_back(sk.joints[j].parent);
      part_of.push_back(parts.part_of_joint[j] == maps::kNoPart ? maps::kBody : parts.part_of_joint[j]);  // drawn as body
      ends.push_back(sk.joints[j].end_site);
    }
    json segs = json::array();
    for (const auto& s : model.segments()) {
      segs.push_back({{"name", s.name}, {"first_row", s.first_row}, {"rows", s.rows},
                      {"source_first_frame", s.source_first_frame}, {"step", s.step}});
    }
    json latent = json::array();
    for (Eigen::Index i = 0; i < X.rows(); ++i) latent.push_back({X(i, 0), X(i, 1)});
    json part_names = json::array();
    for (int p = 0; p < maps::kPartCount; ++p) part_names.push_back(std::string(maps::part_title(p)));
    const auto& g = model.gp();
    summary = {
        {"name", name},
        {"frames", model.latent().rows()},
        {"features", g.features()},
        {"latent_dim", model.latent_dim()},
        {"encoding", motion::encoding_name(model.encoding().kind())},
        {"frame_time", model.frame_time()},
        {"box", box_json(box)},
        {"joints", joints},
        {"parents", parents},
        {"end_site", ends},
        {"part_of_joint", part_of},
        {"parts", part_names},
        {"part_warnings", parts.warnings},
        {"root", motion::pelvis_joint(sk)},
        {"size", motion::skeleton_size(sk)},
        {"ground", ground},
        {"top", top},
        {"segments", segs},
        {"latent", latent},
        {"point_heights", point_heights},
        {"params", {{"alpha", g.alpha()}, {"beta", g.beta()}, {"gamma", g.gamma()}, {"plain", g.plain()}}},
    };
  }

  std::shared_ptr<const maps::GridPoses> poses(int grid) {
    std::lock_guard lock(cache_mutex);
    for (auto it = grid_poses.begin(); it != grid_poses.end(); ++it) {
      if (it->first == grid) {
        grid_poses.splice(grid_poses.begin(), grid_poses, it);
        return grid_poses.front().second;
      }
    }
    // Drop first, so the old set's memory is free before the new one is made
    // (requests holding it keep their shared_ptr).
    while (grid_poses.size() >= kGridCacheEntries) grid_poses.pop_back();
    maps::GridPoseOptions o;
    o.grid = grid;
    grid_poses.emplace_front(grid, std::make_shared<const maps::GridPoses>(maps::compute_grid_poses(model, o)));
    return grid_poses.front().second;
  }
  std::size_t cached_grids() {
    std::lock_guard lock(cache_mutex);
    return grid_poses.size();
  }

  std::shared_ptr<const maps::PoseMaps> pose_maps(const std::string& spec, int grid, int levels,
                                                  maps::Normalization norm = maps::parse_normalization(maps::kDefaultNormalization)) {
    auto gp = poses(grid);
    const std::string key = fmt::format("{}|{}|{}|{}", grid, levels, maps::normalization_name(norm), spec);
    {
      std::lock_guard lock(cache_mutex);
      for (auto it = maps_cache.begin(); it != maps_cache.end(); ++it) {
        if (it->first == key) {
          maps_cache.splice(maps_cache.begin(), maps_cache, it);
          return maps_cache.front().second;
        }
      }
    }
    const maps::BasePose base = maps::resolve_base_pose(model, spec);
    maps::MapOptions mo;
    mo.levels = levels;
    mo.normalization = norm;
    auto m = std::make_shared<const maps::PoseMaps>(maps::compute_pose_maps(model, *gp, parts, base, mo));
    std::lock_guard lock(cache_mutex);
    maps_cache.emplace_front(key, m);
    while (maps_cache.size() > 8) maps_cache.pop_back();
    return m;
  }
};

// ----------------------------------------------------------- training job

struct TrainSettings {
  int every = 1;
  motion::EncodingKind encoding = motion::EncodingKind::Paper;
  int iterations = 300;
  gp::OptimizerKind optimizer = gp::OptimizerKind::Scg;
  bool back_constraints = false;
  std::vector<std::optional<motion::ClipSelection>> selections;  // per clip of the snapshot
};

// The training pipeline (model::train_pose_model) on clips in memory, with the
// studio's limits on the dataset.
model::PoseModel train_studio_model(const std::vector<motion::Clip>& clips, const TrainSettings& s,
                               const gp::IterationCallback& callback, const std::atomic<bool>* stop,
                               const gp::WarningSink& warn) {
  for (const auto& c : clips) {
    // As `posemap train`: a rig of thousands of joints would train for ages.
    if (c.skeleton.joints.size() > 2000)
      fail("clip '{}' has {} joints and End Sites; the studio trains on skeletons of at most 2000", c.name,
           c.skeleton.joints.size());
  }
  motion::DatasetOptions dopt;
  dopt.every = s.every;
  dopt.selections = s.selections;
  motion::Dataset data = motion::build_dataset(clips, dopt);
  for (const std::string& note : data.notes) warn(note);  // clips retargeted to the first one's skeleton
  if (data.rows() < 3) fail("the dataset has {} frames; training needs at least 3", data.rows());
  // The limits of `posemap train`: the sparse GP above gp::kSparseAboveRows
  // rows, and a refusal (naming 'every') when even that would not fit.
  gp::ModelChoice choice;
  choice.kind = gp::resolve_model_kind({gp::ModelKind::Auto, gp::kDefaultInducing}, data.rows());
  if (choice.kind == gp::ModelKind::Sparse && s.back_constraints)
    fail("the dataset has {} frames: above {} the studio trains the sparse model, which has no back-constraints; "
         "raise 'every' or turn back-constraints off",
         data.rows(), gp::kSparseAboveRows);
  gp::check_fits(gp::estimate_training(choice.kind, data.rows(), data.skeleton.channel_count, 2, choice.inducing,
                                       s.iterations),
                 gp::available_memory_bytes(), 2);
  gp::SgplvmOptions so;
  so.latent_dim = 2;
  so.warn = warn;
  gp::TrainOptions to;
  to.optimizer = s.optimizer;
  to.optimizer_options.max_iterations = s.iterations;
  to.optimizer_options.callback = callback;
  to.optimizer_options.stop = stop;
  to.back_constraints = s.back_constraints;
  return model::train_pose_model(data, s.encoding, so, to, choice).model;
}

struct Job {
  std::mutex m;
  int id = 0;
  std::string state = "idle";  // idle, running, done, cancelled, failed
  int iteration = 0, total = 0;
  std::vector<double> objective;
  double gradient_norm = 0;
  std::chrono::steady_clock::time_point started;
  double seconds = 0;
  std::string error, message;
  std::vector<std::string> warnings;
  bool model_ready = false;
  json settings;
  std::atomic<bool> cancel{false};
  bool keep_partial = false;                     // Cancel: load the partial model
  std::shared_ptr<model::PoseModel> partial;        // a cancelled job's model, not loaded
};

}  // namespace

// ================================================================ the server

struct StudioServer::Impl {
  ServerOptions options;
  GuardedHttpServer http;
  int bound_port = -1;
  std::thread listener;

  std::mutex state_mutex;  // guards model, clips, synth results
  std::shared_ptr<ModelState> model;
  std::vector<motion::Clip> clips;
  std::map<int, std::string> synth_bvh;  // id -> BVH text (the newest few)
  int next_synth = 1;
  int model_revision = 0;  // +1 per model change: pages poll /api/status for it
  int clips_revision = 0;  // +1 per clip change

  Job job;
  std::thread job_thread;

  explicit Impl(ServerOptions o) : options(std::move(o)) { routes(); }

  std::shared_ptr<ModelState> current() {
    std::lock_guard lock(state_mutex);
    return model;
  }
  std::shared_ptr<ModelState> require_model() {
    auto m = current();
    if (!m) http_fail(409, "no model yet: train one (POST /api/train) or open one (POST /api/model)");
    return m;
  }

  int grid_param(const httplib::Request& req, int fallback = 100) {
    return param_int(req, "grid", fallback, 2, options.max_grid);
  }

  json clips_json() {
    json a = json::array();
    for (const auto& c : clips) {
      a.push_back({{"name", c.name}, {"frames", c.frame_count()}, {"frame_time", c.frame_time},
                   {"joints", c.skeleton.joints.size()}, {"channels", c.skeleton.channel_count}});
    }
    return a;
  }

  json job_json(std::size_t since) {
    std::lock_guard lock(job.m);
    json j = {{"id", job.id}, {"state", job.state}, {"iteration", job.iteration}, {"total", job.total},
              {"gradient_norm", job.gradient_norm}, {"settings", job.settings},
              {"model_ready", job.model_ready}, {"partial_available", job.partial != nullptr},
              {"warnings", job.warnings}};
    double elapsed = job.seconds;
    if (job.state == "running") {
      elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count();
      if (job.iteration > 0 && job.total > 0) j["remaining"] = elapsed / job.iteration * (job.total - job.iteration);
    }
    j["elapsed"] = elapsed;
    since = std::min(since, job.objective.size());
    j["since"] = since;
    j["objective"] = std::vector<double>(job.objective.begin() + static_cast<std::ptrdiff_t>(since), job.objective.end());
    if (!job.objective.empty()) j["objective_now"] = job.objective.back();
    if (!job.error.empty()) j["error"] = job.error;
    if (!job.message.empty()) j["message"] = job.message;
    return j;
  }

  void set_model(model::PoseModel m, std::string name) {
    auto s = std::make_shared<ModelState>(std::move(m), std::move(name));
    std::lock_guard lock(state_mutex);
    s->summary["id"] = ++model_revision;
    model = std::move(s);
    synth_bvh.clear();
  }

  void add_clip(motion::Clip c) {
    std::lock_guard lock(state_mutex);
    ++clips_revision;
    auto it = std::find_if(clips.begin(), clips.end(), [&](const motion::Clip& o) { return o.name == c.name; });
    if (it != clips.end()) *it = std::move(c);
    else clips.push_back(std::move(c));
  }

  void start_job(const TrainSettings& s, json settings) {
    std::vector<motion::Clip> snapshot;
    {
      std::lock_guard lock(state_mutex);
      snapshot = clips;
    }
    if (snapshot.empty()) http_fail(409, "no clips to train on: upload BVH clips (POST /api/clips) or load the samples");
    std::lock_guard lock(job.m);
    if (job.state == "running") http_fail(409, "a training job is already running (cancel it first)");
    if (job_thread.joinable()) job_thread.join();  // the previous job has finished
    job.id += 1;
    job.state = "running";
    job.iteration = 0;
    job.total = s.iterations;
    job.objective.clear();
    job.gradient_norm = 0;
    job.started = std::chrono::steady_clock::now();
    job.seconds = 0;
    job.error.clear();
    job.message.clear();
    job.warnings.clear();
    job.model_ready = false;
    job.settings = std::move(settings);
    job.cancel = false;
    job.keep_partial = false;
    job.partial.reset();
    job_thread = std::thread([this, s, clips = std::move(snapshot)] { run_job(clips, s); });
  }

  void run_job(const std::vector<motion::Clip>& clips_in, const TrainSettings& s) {
    auto callback = [this](const gp::IterationInfo& info) {
      std::lock_guard lock(job.m);
      job.iteration = info.iteration;
      job.objective.push_back(info.objective);
      job.gradient_norm = info.gradient_norm;
      return !job.cancel.load();
    };
    auto warn = [this](const std::string& w) {
      std::lock_guard lock(job.m);
      if (job.warnings.size() < 20) job.warnings.push_back(w);
    };
    try {
      model::PoseModel m = train_studio_model(clips_in, s, callback, &job.cancel, warn);
      std::string name;
      for (const auto& c : clips_in) name += (name.empty() ? "" : "+") + c.name;
      // A cancelled job keeps the previous model unless the user asked for
      // the partial one (or there is no previous model).
      bool keep_partial = false;
      {
        std::lock_guard lock(job.m);
        keep_partial = job.keep_partial;
      }
      const bool load = !job.cancel || keep_partial || !current();
      if (load) set_model(std::move(m), name);
      std::lock_guard lock(job.m);
      job.model_ready = load;
      if (!load) {
        job.partial = std::make_shared<model::PoseModel>(std::move(m));
        job.settings["name"] = name;
      }
      if (job.cancel) {
        job.state = "cancelled";
        job.message = load ? fmt::format("stopped at iteration {}; the model so far is loaded", job.iteration)
                           : fmt::format("stopped at iteration {}; the previous model is kept "
                                         "(POST /api/train/partial loads the partial one)", job.iteration);
      } else {
        job.state = "done";
        job.message = fmt::format("{} iterations", job.iteration);
      }
    } catch (const std::exception& e) {
      std::lock_guard lock(job.m);
      job.state = job.cancel ? "cancelled" : "failed";
      job.error = e.what();
    }
    std::lock_guard lock(job.m);
    job.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count();
  }

  void stop_job() {
    job.cancel = true;
    if (job_thread.joinable()) job_thread.join();
  }

  // A clip that cannot be trained with the clips already added is refused
  // when it is added, not at Train (the dataset's own check, so the message
  // names the first difference).
  void check_clip_fits(const motion::Clip& c) {
    std::lock_guard lock(state_mutex);
    for (const auto& o : clips) {
      if (o.name == c.name) continue;  // replaced
      try {
        motion::DatasetOptions dopt;
        dopt.drop_tpose = false;
        dopt.selections = {motion::ClipSelection{0, 1}, motion::ClipSelection{0, 1}};
        (void)motion::build_dataset({o, c}, dopt);
      } catch (const Error& e) {
        http_fail(400, "{}.bvh cannot be trained with the clips already added: {} (remove them first)", c.name, e.what());
      }
      return;
    }
  }

  // "frames": {"CLIP": [begin, end]} (0-based, end exclusive, -1 = to the end).
  std::vector<std::optional<motion::ClipSelection>> clip_selections(const json& body, json& echo) {
    std::vector<std::optional<motion::ClipSelection>> out;
    if (!body.contains("frames") || body["frames"].is_null()) return out;
    const json& f = body["frames"];
    if (!f.is_object()) http_fail(400, "'frames' must be an object {{\"CLIP\": [begin, end]}}");
    std::lock_guard lock(state_mutex);
    out.resize(clips.size());
    for (const auto& [name, range] : f.items()) {
      auto it = std::find_if(clips.begin(), clips.end(), [&](const motion::Clip& c) { return c.name == name; });
      if (it == clips.end()) http_fail(400, "'frames': no clip named '{}'", name.substr(0, 80));
      if (!range.is_array() || range.size() != 2 || !range[0].is_number_integer() || !range[1].is_number_integer())
        http_fail(400, "'frames'.{} must be [begin, end] (integers; end -1 = to the end)", name.substr(0, 80));
      const int n = it->frame_count();
      const long long b = range[0].get<long long>(), e = range[1].get<long long>();
      if (b < 0 || b >= n || (e != -1 && (e <= b || e > n)))
        http_fail(400, "'frames'.{} = [{}, {}] is outside the clip's {} frames (0 <= begin < end <= {})",
                  name.substr(0, 80), b, e, n, n);
      out[static_cast<std::size_t>(it - clips.begin())] = motion::ClipSelection{static_cast<int>(b), static_cast<int>(e)};
      echo[name] = {b, e};
    }
    return out;
  }

  // Keys far outside the latent box decode to extrapolated poses that no
  // clip holds (and a key at 1e6 to the mean pose with h = −∞).
  static void check_key_inside(const maps::LatentBox& b, const Eigen::Vector2d& x, const std::string& what) {
    const double wx = b.x1 - b.x0, wy = b.y1 - b.y0;
    if (x[0] < b.x0 - wx || x[0] > b.x1 + wx || x[1] < b.y0 - wy || x[1] > b.y1 + wy)
      http_fail(400, "{} = ({:.4g}, {:.4g}) is far outside the latent box [{:.4g}, {:.4g}] x [{:.4g}, {:.4g}] "
                     "(at most one box width beyond it)", what, x[0], x[1], b.x0, b.x1, b.y0, b.y1);
  }

  void handle_query(ModelState& m, const json& body, httplib::Response& res) {
    check_fields(body, {"labels", "levels", "base", "threshold", "grid", "limit", "normalize", "nearest"},
                 "POST /api/query");
    const int grid = body_int(body, "grid", maps::kDefaultGrid, 2, options.max_grid);
    const int levels = body_int(body, "levels", maps::kDefaultLevels, 1, 256);
    const std::string base = body_string(body, "base", std::string(maps::kDefaultBase));
    check_spec_is_local(base, "base");
    const maps::Normalization norm =
        maps::parse_normalization(body_string(body, "normalize", std::string(maps::kDefaultNormalization)));
    const bool nearest = body_bool(body, "nearest", true);
    maps::Query q;
    q.levels = levels;
    if (!body.contains("labels")) http_fail(400, "'labels' is required: five labels L0..L{} (right leg, left leg, right arm, left arm, body)", levels);
    const json& lj = body["labels"];
    if (lj.is_string()) {
      q.labels = maps::parse_labels(lj.get<std::string>());
    } else if (lj.is_array() && lj.size() == maps::kPartCount) {
      for (int p = 0; p < maps::kPartCount; ++p) {
        if (lj[p].is_string()) q.labels[p] = maps::parse_labels(fmt::format("{0},{0},{0},{0},{0}", lj[p].get<std::string>()))[0];
        else if (lj[p].is_number_integer()) q.labels[p] = label_number(lj[p], p, levels);
        else http_fail(400, "labels[{}] must be an integer 0..{} or a string like \"L2\"", p, levels);
      }
    } else {
      http_fail(400, "'labels' must be five labels, e.g. [1, 1, 1, 2, 2] or \"L1,L1,L1,L2,L2\"");
    }
    for (int p = 0; p < maps::kPartCount; ++p) {
      if (q.labels[p] < 0 || q.labels[p] > levels) http_fail(400, "labels[{}] = {} is outside L0..L{}", p, q.labels[p], levels);
    }
    q.threshold = body_threshold(body);
    const auto maps = m.pose_maps(base, grid, levels, norm);
    const maps::QueryAnswer a = maps::run_query(m.model, *maps, q);
    std::string mask(a.mask.size(), '0');
    for (std::size_t i = 0; i < a.mask.size(); ++i) if (a.mask[i]) mask[i] = '1';
    const int limit = body_int(body, "limit", 20, 0, 1000);
    auto list = [limit](const std::vector<maps::Candidate>& cs) {
      json out = json::array();
      for (const auto& c : cs) {
        if (static_cast<int>(out.size()) >= limit) break;
        out.push_back({{"rank", c.rank}, {"cell", c.cell}, {"x", {c.x[0], c.x[1]}}, {"height", c.height},
                       {"score", c.score}, {"level", c.level}, {"region_cells", c.region_cells}});
      }
      return out;
    };
    json j = {{"grid", grid}, {"box", box_json(maps->grid.box)}, {"levels", levels},
              {"normalization", std::string(maps::normalization_name(norm))},
              {"labels", maps::format_labels(q.labels)}, {"threshold_height", a.threshold_height},
              {"cells", a.cells}, {"captured_matches", a.captured_matches},
              {"confident_cells", a.confident_cells}, {"mask", mask}, {"candidates", list(a.candidates)}, {"message", a.message},
              {"binding", a.binding}};
    if (q.threshold.kind == maps::Threshold::Kind::Percentile) j["threshold_percentile"] = q.threshold.value;
    if (a.max_threshold) j["max_threshold"] = *a.max_threshold;
    j["captured"] = maps::query_to_json(a, limit)["captured"];
    if (a.empty() && nearest) {
      j["nearest"] = list(a.nearest);
      j["nearest_distance"] = a.nearest_distance;
    }
    send_json(res, j);
  }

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

  // ------------------------------------------------------------- routes
  void routes() {
    configure_guard();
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

    http.Get("/api", guarded([](const httplib::Request&, httplib::Response& res) {
      send_json(res, json{{"name", "posemap studio API"}, {"docs", "docs/api.md"},
                          {"routes", {"GET /api/status", "GET /api/model", "GET /api/model/file", "POST /api/model",
                                      "GET /api/latent/grid", "GET /api/latent.png", "GET /api/maps",
                                      "GET /api/maps/{part}.png", "GET /api/pose", "GET /api/pose.bvh", "GET /api/clip",
                                      "POST /api/query", "POST /api/synth", "GET /api/synth/{id}.bvh",
                                      "GET /api/clips", "POST /api/clips", "POST /api/clips/samples",
                                      "DELETE /api/clips", "DELETE /api/clips/{name}", "GET /api/train",
                                      "POST /api/train", "POST /api/train/cancel", "POST /api/train/partial"}}});
    }));

    http.Get("/api/status", guarded([this](const httplib::Request&, httplib::Response& res) {
      json j = {{"version", POSEMAP_VERSION}, {"web", !web_assets().empty()}};
      auto m = current();
      j["model"] = m ? json{{"name", m->name}, {"frames", m->model.latent().rows()}, {"id", m->summary.value("id", 0)}}
                     : json(nullptr);
      {
        std::lock_guard lock(state_mutex);
        j["clips"] = clips_json();
        j["model_revision"] = model_revision;
        j["clips_revision"] = clips_revision;
      }
      j["defaults"] = query_defaults_json();
      j["max_every"] = kMaxEvery;
      j["job"] = job_json(SIZE_MAX);
      send_json(res, j);
    }));

    // ---- model
    http.Get("/api/model", guarded([this](const httplib::Request&, httplib::Response& res) {
      send_json(res, require_model()->summary);
    }));
    http.Get("/api/model/file", guarded([this](const httplib::Request&, httplib::Response& res) {
      auto m = require_model();
      res.set_header("Content-Disposition", "attachment; filename=\"model.posemap.json\"");
      res.set_content(model_to_text(m->model), "application/json");
    }));
    http.Post("/api/model", guarded([this](const httplib::Request& req, httplib::Response& res) {
      if (req.body.empty()) http_fail(400, "the body must be a model file (posemap train -o MODEL)");
      set_model(model_from_text(req.body), req.has_param("name") ? req.get_param_value("name") : "uploaded");
      send_json(res, current()->summary);
    }));

    // ---- latent picture
    http.Get("/api/latent/grid", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      const int grid = grid_param(req);
      auto poses = m->poses(grid);
      const auto field = maps::latent_field_from(poses->grid, poses->height);
      json h = json::array();
      for (Eigen::Index i = 0; i < field.height.size(); ++i) h.push_back(round_to(field.height[i], 1e3));
      send_json(res, json{{"grid", grid}, {"box", box_json(field.grid.box)}, {"height", h},
                          {"min", field.min}, {"max", field.max}});
    }));
    http.Get("/api/latent.png", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      const int grid = grid_param(req);
      maps::LatentPictureOptions o;
      o.size = param_int(req, "size", 640, 64, 2048);
      auto poses = m->poses(grid);
      const Image img = maps::render_latent_picture(m->model, maps::latent_field_from(poses->grid, poses->height), o);
      res.set_content(img.encode_png(), "image/png");
    }));

    // ---- pose maps
    http.Get("/api/maps", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      const int grid = grid_param(req);
      const int levels = param_int(req, "levels", 5, 1, 256);
      const std::string spec = req.has_param("base") ? req.get_param_value("base") : std::string(maps::kDefaultBase);
      check_spec_is_local(spec, "base");
      const maps::Normalization norm = maps::parse_normalization(
          req.has_param("normalize") ? req.get_param_value("normalize") : std::string(maps::kDefaultNormalization));
      auto maps = m->pose_maps(spec, grid, levels, norm);
      const auto& sk = m->model.skeleton();
      motion::WorldPose wp;
      json base = {{"spec", maps->base.spec}, {"description", maps->base.description},
                   {"training_row", maps->base.training_row},
                   {"positions", positions_json(sk, maps->base.channels.data(), wp)}};
      base["latent"] = maps->base.latent ? json{(*maps->base.latent)[0], (*maps->base.latent)[1]} : json(nullptr);
      json parts = json::array();
      for (int p = 0; p < maps::kPartCount; ++p) {
        json b = json::array();
        for (double v : maps->b[p]) b.push_back(static_cast<int>(std::lround(v)));
        json names = json::array();
        for (int j : maps->parts.joints[p]) names.push_back(sk.joints[j].name);
        const auto [dmin, dmax] = std::minmax_element(maps->d[p].begin(), maps->d[p].end());
        parts.push_back({{"key", std::string(maps::part_key(p))}, {"title", std::string(maps::part_title(p))},
                         {"joints", names}, {"b", b}, {"level", maps->level[p]},
                         {"d_min", maps->d[p].empty() ? 0.0 : *dmin}, {"d_max", maps->d[p].empty() ? 0.0 : *dmax},
                         {"knots", maps->knots[p]}});
      }
      send_json(res, json{{"grid", grid}, {"box", box_json(maps->grid.box)}, {"levels", levels},
                          {"normalization", std::string(maps::normalization_name(norm))},
                          {"base", base}, {"parts", parts}});
    }));
    http.Get(R"(/api/maps/([A-Za-z0-9_ ]+)\.png)", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      const std::string which = req.matches[1];
      int part = -1;
      if (which.size() == 1 && which[0] >= '0' && which[0] <= '4') part = which[0] - '0';
      else part = maps::parse_part(which);
      const int grid = grid_param(req);
      const int levels = param_int(req, "levels", 5, 1, 256);
      const std::string spec = req.has_param("base") ? req.get_param_value("base") : std::string(maps::kDefaultBase);
      check_spec_is_local(spec, "base");
      const maps::Normalization norm = maps::parse_normalization(
          req.has_param("normalize") ? req.get_param_value("normalize") : std::string(maps::kDefaultNormalization));
      maps::MapPictureOptions o;
      o.size = param_int(req, "size", 400, 32, 2048);
      const Image img = maps::render_pose_map(m->model, *m->pose_maps(spec, grid, levels, norm), part, o);
      res.set_content(img.encode_png(), "image/png");
    }));

    // ---- poses
    http.Get("/api/pose", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      Eigen::MatrixXd X(1, 2);
      X(0, 0) = param_number(req, "x");
      X(0, 1) = param_number(req, "y");
      // One prediction gives f(x), σ²(x) and so h(x) (the hover calls this
      // for every mouse move; it predicted three times before).
      double height = 0.0, variance = 0.0;
      const motion::FrameMatrix ch = m->model.pose_channels(X, &variance, &height);
      json j = {{"x", {X(0, 0), X(0, 1)}}, {"height", height}, {"variance", variance}};
      if (req.get_param_value("positions") != "0") {
        thread_local motion::WorldPose wp;  // no allocation per request
        j["positions"] = positions_json(m->model.skeleton(), ch.row(0).data(), wp);
      }
      if (req.get_param_value("channels") != "0") {
        json c = json::array();
        for (Eigen::Index i = 0; i < ch.cols(); ++i) c.push_back(round_to(ch(0, i), 1e6));
        j["channels"] = c;
      }
      send_json(res, j);
    }));
    // A training clip, to play it back: its frames' world positions and their
    // latent points.  The captured frames when the clip the model was
    // trained on is still loaded (same name, same joints, enough frames);
    // otherwise the model's reconstruction f(x_i) of its rows, decoded as a
    // sequence so the root moves as captured.
    http.Get("/api/clip", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      m->model.require_motion("a clip");
      const auto& segs = m->model.segments();
      const int k = param_int(req, "segment", 0, 0, static_cast<int>(segs.size()) - 1);
      const motion::Segment& seg = segs[static_cast<std::size_t>(k)];
      const auto& sk = m->model.skeleton();
      motion::FrameMatrix frames;
      std::string source = "reconstructed";
      {
        std::lock_guard lock(state_mutex);
        for (const auto& c : clips) {
          if (c.name != seg.name || c.skeleton.channel_count != sk.channel_count ||
              c.skeleton.joints.size() != sk.joints.size())
            continue;
          bool same = true;
          for (std::size_t j = 0; j < sk.joints.size(); ++j) same = same && c.skeleton.joints[j].name == sk.joints[j].name;
          const long last = seg.source_first_frame + static_cast<long>(seg.rows - 1) * seg.step;
          if (!same || last >= c.frame_count()) continue;
          frames.resize(seg.rows, sk.channel_count);
          for (int r = 0; r < seg.rows; ++r) frames.row(r) = c.frames.row(seg.source_first_frame + r * seg.step);
          source = "captured";
        }
      }
      const Eigen::MatrixXd X = m->model.latent().middleRows(seg.first_row, seg.rows);
      if (source != "captured") {
        Eigen::MatrixXd F;
        m->model.predict(X, &F, nullptr);
        frames = m->model.encoding().decode(F);
      }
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
      json path = json::array();
      for (Eigen::Index r = 0; r < X.rows(); ++r) path.push_back({X(r, 0), X(r, 1)});
      send_json(res, json{{"segment", k}, {"name", seg.name}, {"first_row", seg.first_row}, {"frames", seg.rows},
                          {"frame_time", m->model.frame_time()}, {"source", source}, {"positions", positions},
                          {"path", path}});
    }));
    http.Get("/api/pose.bvh", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      Eigen::MatrixXd X(1, 2);
      X(0, 0) = param_number(req, "x");
      X(0, 1) = param_number(req, "y");
      motion::Clip clip;
      clip.name = "pose";
      clip.skeleton = m->model.skeleton();
      clip.frame_time = m->model.frame_time();
      clip.frames = m->model.pose_channels(X);
      res.set_header("Content-Disposition", "attachment; filename=\"pose.bvh\"");
      res.set_content(motion::format_bvh(clip), "text/plain; charset=utf-8");
    }));

    // ---- query
    http.Post("/api/query", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      const json body = parse_body(req);
      handle_query(*m, body, res);
    }));

    // ---- synthesis
    http.Post("/api/synth", guarded([this](const httplib::Request& req, httplib::Response& res) {
      auto m = require_model();
      const json body = parse_body(req);
      check_fields(body, {"keys", "path", "tempo", "frames_per_segment", "smooth", "base", "levels", "threshold",
                          "grid", "normalize", "nearest", "foot_lock"}, "POST /api/synth");
      if (!body.contains("keys") || !body["keys"].is_array()) http_fail(400, "'keys' must be an array of key points");
      const json& kj = body["keys"];
      if (kj.size() < 2) http_fail(400, "at least two key points are needed (a start and an end)");
      if (kj.size() > 200) http_fail(400, "at most 200 key points");
      std::vector<synth::KeySpec> keys;
      for (std::size_t i = 0; i < kj.size(); ++i) {
        const json& k = kj[i];
        const std::string what = fmt::format("keys[{}]", i);
        if (k.is_object() && k.contains("x")) {
          const Eigen::Vector2d x = latent_point(k["x"], what + ".x");
          check_key_inside(m->box, x, what);
          synth::KeySpec s;
          s.kind = synth::KeySpec::Kind::Latent;
          s.x = x;
          s.text = fmt::format("x:{},{}", x[0], x[1]);
          keys.push_back(s);
        } else if (k.is_object() && k.contains("spec") && k["spec"].is_string()) {
          const std::string spec = k["spec"].get<std::string>();
          check_spec_is_local(spec, what.c_str());
          keys.push_back(synth::parse_key_spec(spec));
        } else if (k.is_string()) {
          check_spec_is_local(k.get<std::string>(), what.c_str());
          keys.push_back(synth::parse_key_spec(k.get<std::string>()));
        } else {
          http_fail(400, "{} must be {{\"x\": [x, y]}} or {{\"spec\": \"frame:CLIP:INDEX\"}}", what);
        }
      }
      synth::QueryContext ctx;
      ctx.base = body_string(body, "base", std::string(maps::kDefaultBase));
      check_spec_is_local(ctx.base, "base");
      ctx.levels = body_int(body, "levels", maps::kDefaultLevels, 1, 256);
      ctx.threshold = body_threshold(body);
      ctx.grid = body_int(body, "grid", maps::kDefaultGrid, 2, options.max_grid);
      ctx.normalization = maps::parse_normalization(body_string(body, "normalize", std::string(maps::kDefaultNormalization)));
      ctx.nearest = body_bool(body, "nearest", true);
      synth::SynthOptions o;
      o.path = synth::parse_path_kind(body_string(body, "path", "linear"));
      o.frames_per_segment = body_int(body, "frames_per_segment", 30, 1, 2000);
      const std::string tempo = body_string(body, "tempo", "fixed");
      if (tempo != "fixed" && tempo != "data") http_fail(400, "'tempo' must be \"fixed\" or \"data\"");
      o.tempo_data = tempo == "data";
      o.smooth = body_bool(body, "smooth", false);
      o.foot_lock = body_bool(body, "foot_lock", true);
      // Before any work: a fixed tempo gives (keys - 1) × frames_per_segment frames.
      if (!o.tempo_data && (kj.size() - 1) * static_cast<std::size_t>(o.frames_per_segment) > kMaxSynthFrames) {
        http_fail(400, "the motion would have {} frames ({} keys × {} frames_per_segment; at most {})",
                  (kj.size() - 1) * static_cast<std::size_t>(o.frames_per_segment), kj.size(),
                  o.frames_per_segment, kMaxSynthFrames);
      }
      const auto resolved = synth::resolve_keys(m->model, keys, ctx);
      const synth::SynthResult r = synth::synthesize(m->model, resolved, o);
      if (r.clip.frame_count() > static_cast<int>(kMaxSynthFrames))
        http_fail(400, "the motion would have {} frames (at most {})", r.clip.frame_count(), kMaxSynthFrames);
      const auto& sk = m->model.skeleton();
      json positions = json::array();
      motion::WorldPose wp;
      for (int f = 0; f < r.clip.frame_count(); ++f) {
        motion::forward_kinematics(sk, r.clip.frames.row(f).data(), wp);
        for (const auto& p : wp.position) {
          positions.push_back(round_to(p.x(), 1e4));
          positions.push_back(round_to(p.y(), 1e4));
          positions.push_back(round_to(p.z(), 1e4));
        }
      }
      json path = json::array();
      for (Eigen::Index i = 0; i < r.path.rows(); ++i) path.push_back({r.path(i, 0), r.path(i, 1)});
      json rk = json::array();
      for (std::size_t i = 0; i < r.keys.size(); ++i) {
        rk.push_back({{"spec", r.keys[i].spec.text}, {"x", {r.keys[i].x[0], r.keys[i].x[1]}},
                      {"description", r.keys[i].description},
                      {"frame", i < r.key_frames.size() ? r.key_frames[i] : -1}});
      }
      int id = 0;
      {
        std::lock_guard lock(state_mutex);
        id = next_synth++;
        synth_bvh[id] = motion::format_bvh(r.clip);
        while (synth_bvh.size() > 16) synth_bvh.erase(synth_bvh.begin());
      }
      json h = json::array();
      for (Eigen::Index i = 0; i < r.height.size(); ++i) h.push_back(round_to(r.height[i], 1e3));
      send_json(res, json{{"id", id}, {"frames", r.clip.frame_count()}, {"frame_time", r.clip.frame_time},
                          {"joints", sk.joints.size()}, {"path", path}, {"height", h}, {"key_frames", r.key_frames},
                          {"keys", rk}, {"mean_height", r.mean_height}, {"straight_mean_height", r.straight_mean_height},
                          {"latent_length", r.latent_length}, {"tempo", r.tempo}, {"positions", positions},
                          {"bvh_url", fmt::format("/api/synth/{}.bvh", id)}});
    }));
    http.Get(R"(/api/synth/(\d{1,9})\.bvh)", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const int id = std::stoi(req.matches[1]);
      std::string text;
      {
        std::lock_guard lock(state_mutex);
        auto it = synth_bvh.find(id);
        if (it == synth_bvh.end()) http_fail(404, "no generated motion {} (only the newest 16 are kept)", id);
        text = it->second;
      }
      res.set_header("Content-Disposition", fmt::format("attachment; filename=\"motion-{}.bvh\"", id));
      res.set_content(text, "text/plain; charset=utf-8");
    }));

    // ---- clips
    http.Get("/api/clips", guarded([this](const httplib::Request&, httplib::Response& res) {
      std::lock_guard lock(state_mutex);
      send_json(res, json{{"clips", clips_json()}});
    }));
    http.Post("/api/clips/samples", guarded([this](const httplib::Request&, httplib::Response& res) {
      for (auto& c : builtin_sample_clips()) {
        check_clip_fits(c);
        add_clip(std::move(c));
      }
      std::lock_guard lock(state_mutex);
      send_json(res, json{{"clips", clips_json()}});
    }));
    http.Post("/api/clips", guarded([this](const httplib::Request& req, httplib::Response& res) {
      std::string name = req.has_param("name") ? req.get_param_value("name") : "clip";
      if (name.empty() || name.size() > 200) http_fail(400, "a clip name must have 1..200 characters");
      if (lower(name).size() > 4 && lower(name).ends_with(".bvh")) name.resize(name.size() - 4);
      if (req.body.empty()) http_fail(400, "the body must be the text of a BVH file");
      motion::Clip c = motion::parse_bvh(req.body, name + ".bvh");
      c.name = name;
      if (c.frame_count() < 1) http_fail(400, "{}.bvh has no frames", name);
      check_clip_fits(c);
      json warnings = json::array();
      // 120 Hz captures: neighbouring frames are nearly equal, and 3000 rows
      // are 25 s.  Suggest the step that brings the clip near 30 Hz.
      if (c.frame_time > 0 && 1.0 / c.frame_time > 45.0) {
        const int every = std::max(2, static_cast<int>(std::lround(1.0 / (30.0 * c.frame_time))));
        warnings.push_back(fmt::format("{} is captured at {:.0f} Hz: set Subsample to {} to train at about {:.0f} Hz",
                                       name, 1.0 / c.frame_time, every, 1.0 / (every * c.frame_time)));
      }
      add_clip(std::move(c));
      std::lock_guard lock(state_mutex);
      send_json(res, json{{"clips", clips_json()}, {"warnings", warnings}});
    }));
    http.Delete("/api/clips", guarded([this](const httplib::Request&, httplib::Response& res) {
      std::lock_guard lock(state_mutex);
      clips.clear();
      ++clips_revision;
      send_json(res, json{{"clips", clips_json()}});
    }));
    http.Delete(R"(/api/clips/(.+))", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const std::string name = req.matches[1];
      std::lock_guard lock(state_mutex);
      auto it = std::find_if(clips.begin(), clips.end(), [&](const motion::Clip& c) { return c.name == name; });
      if (it == clips.end()) http_fail(404, "no clip named '{}'", name);
      clips.erase(it);
      ++clips_revision;
      send_json(res, json{{"clips", clips_json()}});
    }));

    // ---- training
    http.Get("/api/train", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const int since = param_int(req, "since", 0, 0, 100000000);
      send_json(res, job_json(static_cast<std::size_t>(since)));
    }));
    http.Post("/api/train", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const json body = parse_body(req);
      check_fields(body, {"every", "encoding", "iterations", "optimizer", "back_constraints", "latent_dim", "frames"},
                   "POST /api/train");
      TrainSettings s;
      s.every = body_int(body, "every", 1, 1, kMaxEvery);
      s.iterations = body_int(body, "iterations", 300, 1, 100000);
      s.encoding = motion::parse_encoding_name(body_string(body, "encoding", "continuous"));
      s.optimizer = gp::parse_optimizer_name(body_string(body, "optimizer", "scg"));
      s.back_constraints = body_bool(body, "back_constraints", false);
      if (body.contains("latent_dim") && body_int(body, "latent_dim", 2, 1, 100) != 2) {
        http_fail(400, "the studio trains 2-D latent spaces (use `posemap train --latent-dim` for others)");
      }
      json frames = json::object();
      s.selections = clip_selections(body, frames);
      start_job(s, json{{"every", s.every}, {"iterations", s.iterations},
                        {"encoding", motion::encoding_name(s.encoding)},
                        {"optimizer", body_string(body, "optimizer", "scg")},
                        {"back_constraints", s.back_constraints}, {"frames", frames}});
      send_json(res, job_json(0), 202);
    }));
    http.Post("/api/train/cancel", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const json body = parse_body(req);
      check_fields(body, {"keep_partial"}, "POST /api/train/cancel");
      {
        std::lock_guard lock(job.m);
        if (job.state != "running") http_fail(409, "no training job is running");
        job.keep_partial = body_bool(body, "keep_partial", false);
        job.cancel = true;
      }
      send_json(res, job_json(SIZE_MAX));
    }));
    http.Post("/api/train/partial", guarded([this](const httplib::Request&, httplib::Response& res) {
      std::shared_ptr<model::PoseModel> partial;
      std::string name;
      {
        std::lock_guard lock(job.m);
        partial = std::move(job.partial);
        job.partial.reset();
        name = job.settings.value("name", std::string("partial"));
        if (partial) {
          job.model_ready = true;
          job.message = fmt::format("stopped at iteration {}; the partial model is loaded", job.iteration);
        }
      }
      if (!partial) http_fail(409, "no partial model: only a cancelled job keeps one, until the next job starts");
      set_model(std::move(*partial), name);
      send_json(res, current()->summary);
    }));

    // ---- unknown API routes, then the page and its assets
    auto unknown = guarded([](const httplib::Request& req, httplib::Response&) {
      http_fail(404, "no such API route: {} {} (see GET /api)", req.method, req.path);
    });
    http.Get(R"(/api/.*)", unknown);
    http.Post(R"(/api/.*)", unknown);
    http.Delete(R"(/api/.*)", unknown);
    http.Get(R"(/.*)", guarded([](const httplib::Request& req, httplib::Response& res) {
      const std::string& path = req.path;
      if (path.find("..") != std::string::npos || path.find('\\') != std::string::npos) {
        http_fail(400, "bad path '{}'", path.substr(0, 100));
      }
      if (web_assets().empty()) {
        res.status = 503;
        res.set_content(
            "<!doctype html><meta charset=utf-8><title>posemap studio: front end not built</title>"
            "<body style=\"font-family:system-ui;background:#15171a;color:#ddd;padding:40px\">"
            "<h1>The studio front end is not built into this posemap binary</h1>"
            "<p>The JSON API works (<a style=color:#7ab8ff href=/api>/api</a>). To get the page, build the front end "
            "and rebuild posemap:</p><pre style=\"background:#222;padding:12px\">cd web &amp;&amp; npm ci &amp;&amp; npm run build\n"
            "cd .. &amp;&amp; scripts/build.sh</pre></body>",
            "text/html; charset=utf-8");
        return;
      }
      const WebAsset* a = find_web_asset(path);
      if (!a) http_fail(404, "no such page or asset: {}", path.substr(0, 100));
      res.set_header("Cache-Control", "no-cache");
      res.set_content(std::string(a->data), std::string(a->mime).c_str());
    }));
  }
};

// ------------------------------------------------------------ samples

// The paper's three clips, generated in memory (no files needed at run time).
std::vector<motion::Clip> builtin_sample_clips() { return motion::sample_clips(); }

// ------------------------------------------------------------ public API

StudioServer::StudioServer(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}

StudioServer::~StudioServer() { stop(); }

void StudioServer::set_model(model::PoseModel model, std::string name) { impl_->set_model(std::move(model), std::move(name)); }
void StudioServer::add_clip(motion::Clip clip) { impl_->add_clip(std::move(clip)); }
void StudioServer::add_sample_clips() {
  for (auto& c : builtin_sample_clips()) impl_->add_clip(std::move(c));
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
  impl_->stop_job();
  impl_->http.stop();
  if (impl_->listener.joinable()) impl_->listener.join();
}

int StudioServer::port() const { return impl_->bound_port; }

std::size_t StudioServer::cached_grids() const {
  auto m = impl_->current();
  return m ? m->cached_grids() : 0;
}

std::string StudioServer::url() const {
  const std::string& h = impl_->options.host;
  const std::string host = h == "0.0.0.0" ? "127.0.0.1" : (h.find(':') != std::string::npos ? "[" + h + "]" : h);
  return fmt::format("http://{}:{}/", host, impl_->bound_port);
}

}  // namespace posemap::app
