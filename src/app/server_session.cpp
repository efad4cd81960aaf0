// The studio server's state (server_session.h): the model and its caches,
// clips, and the training job.
#include "app/server_session.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <system_error>

#include "base/error.h"
#include "gp/train.h"
#include "gp/train_estimate.h"
#include "maps/query.h"
#include "motion/fk.h"

namespace posemap::app::studio {

namespace {
// The most frames the studio trains the dense model on when back-
// constraints or dynamics need it (the sparse model has neither): about
// half an hour of training at 3,000 frames, beyond which `posemap train`,
// with its checkpoints, is the tool.
constexpr long long kStudioDenseMaxRows = 3000;
}  // namespace

// ------------------------------------------------------------- the model

ModelState::ModelState(model::PoseModel m, std::string n) : model(std::move(m)), name(std::move(n)) {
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
      {"gp", gp::model_kind_name(g.kind())},
      {"latent_dim", model.latent_dim()},
      {"dynamics", g.dynamics() ? g.dynamics()->name() : "none"},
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

std::shared_ptr<const maps::GridPoses> ModelState::poses(int grid, bool keep_heading) {
  std::lock_guard lock(cache_mutex);
  for (auto it = grid_poses.begin(); it != grid_poses.end(); ++it) {
    if (it->first == std::pair{grid, keep_heading}) {
      grid_poses.splice(grid_poses.begin(), grid_poses, it);
      return grid_poses.front().second;
    }
  }
  // Drop first, so the old set's memory is free before the new one is made
  // (requests holding it keep their shared_ptr).
  while (grid_poses.size() >= kGridCacheEntries) grid_poses.pop_back();
  maps::GridPoseOptions o;
  o.grid = grid;
  o.keep_heading = keep_heading;
  grid_poses.emplace_front(std::pair{grid, keep_heading},
                           std::make_shared<const maps::GridPoses>(maps::compute_grid_poses(model, o)));
  return grid_poses.front().second;
}

std::size_t ModelState::cached_grids() {
  std::lock_guard lock(cache_mutex);
  return grid_poses.size();
}

std::shared_ptr<const maps::PoseMaps> ModelState::pose_maps(maps::MapSpec spec) {
  auto gp = poses(spec.grid, spec.keep_heading);
  const std::string key = fmt::format("{}|{}|{}|{}|{}", spec.grid, spec.levels, maps::normalization_name(spec.normalization),
                                      spec.keep_heading, spec.base);
  {
    std::lock_guard lock(cache_mutex);
    for (auto it = maps_cache.begin(); it != maps_cache.end(); ++it) {
      if (it->first == key) {
        maps_cache.splice(maps_cache.begin(), maps_cache, it);
        return maps_cache.front().second;
      }
    }
  }
  spec.parts = parts;
  auto m = std::make_shared<const maps::PoseMaps>(maps::compute_maps(model, *gp, spec));
  std::lock_guard lock(cache_mutex);
  maps_cache.emplace_front(key, m);
  while (maps_cache.size() > 8) maps_cache.pop_back();
  return m;
}

// ----------------------------------------------------------- training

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
  // The plan of `posemap train` (model/train_plan.h), with a ceiling on the
  // dense runs that dynamics ask for.
  model::TrainRequest req;
  req.rows = data.rows();
  req.features = data.skeleton.channel_count;
  req.iterations = s.iterations;
  req.dynamics = s.dynamics.order > 0;
  req.back_constraints = s.back_constraints;
  req.dense_max_rows = kStudioDenseMaxRows;
  const model::TrainPlan plan = model::plan_training(req, gp::available_memory_bytes());
  if (plan.refusal == model::Refusal::DenseCeiling)
    fail("the dataset has {} frames: dynamics need the dense model, which the studio trains on at most {} frames; "
         "raise 'every' or turn dynamics off",
         data.rows(), kStudioDenseMaxRows);
  const gp::ModelChoice choice = plan.choice;
  gp::SgplvmOptions so;
  so.latent_dim = 2;
  so.dynamics = s.dynamics;
  so.warn = warn;
  gp::TrainOptions to;
  to.optimizer = s.optimizer;
  to.optimizer_options.max_iterations = s.iterations;
  to.optimizer_options.callback = callback;
  to.optimizer_options.stop = stop;
  to.back_constraints = s.back_constraints;
  return model::train_pose_model(data, s.encoding, so, to, choice).model;
}

// ----------------------------------------------------------- the session

std::shared_ptr<ModelState> Session::current() {
  std::lock_guard lock(state_mutex);
  return model;
}

std::shared_ptr<ModelState> Session::require_model() {
  auto m = current();
  if (!m) http_fail(409, "no model yet: train one (POST /api/train) or open one (POST /api/model)");
  return m;
}

int Session::grid_param(const httplib::Request& req, int fallback) const {
  return param_int(req, "grid", fallback, 2, options.max_grid);
}

maps::MapSpec Session::map_spec(const httplib::Request& req) const {
  maps::MapSpec spec;
  spec.grid = grid_param(req, maps::kDefaultGrid);
  spec.levels = param_int(req, "levels", maps::kDefaultLevels, 1, 256);
  spec.base = param_string(req, "base", std::string(maps::kDefaultBase));
  check_spec_is_local(spec.base, "base");
  spec.normalization = maps::parse_normalization(param_string(req, "normalize", std::string(maps::kDefaultNormalization)));
  const std::string heading = param_string(req, "keep_heading", "0");
  if (heading != "0" && heading != "1" && heading != "false" && heading != "true")
    http_fail(400, "parameter 'keep_heading' must be 0, 1, false or true, got '{}'", heading.substr(0, 40));
  spec.keep_heading = heading == "1" || heading == "true";
  return spec;
}

maps::MapSpec Session::map_spec(const json& body) const {
  maps::MapSpec spec;
  spec.grid = body_int(body, "grid", maps::kDefaultGrid, 2, options.max_grid);
  spec.levels = body_int(body, "levels", maps::kDefaultLevels, 1, 256);
  spec.base = body_string(body, "base", std::string(maps::kDefaultBase));
  check_spec_is_local(spec.base, "base");
  spec.normalization = maps::parse_normalization(body_string(body, "normalize", std::string(maps::kDefaultNormalization)));
  spec.keep_heading = body_bool(body, "keep_heading", false);
  return spec;
}

json Session::clips_json() const {
  json a = json::array();
  for (const auto& c : clips) {
    a.push_back({{"name", c.name}, {"frames", c.frame_count()}, {"frame_time", c.frame_time},
                 {"joints", c.skeleton.joints.size()}, {"channels", c.skeleton.channel_count}});
  }
  return a;
}

json Session::job_json(std::size_t since) {
  std::lock_guard lock(job.m);
  json j = {{"id", job.id}, {"state", job.state}, {"iteration", job.iteration}, {"total", job.total},
            {"gradient_norm", job.gradient_norm}, {"settings", job.settings},
            {"model_ready", job.model_ready}, {"partial_available", job.partial != nullptr},
            {"warnings", job.warnings}, {"ended", job.ended}};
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

void Session::set_model(model::PoseModel m, std::string name, bool persist) {
  const std::string text = m.to_text();
  const std::string id = model_id_of(text);
  auto s = std::make_shared<ModelState>(std::move(m), std::move(name));
  s->summary["id"] = id;
  bool motion_dropped = false;
  {
    std::lock_guard lock(state_mutex);
    ++model_revision;
    const bool same = model && model->summary["id"] == id;
    model = std::move(s);
    // The same model again keeps its motions; another one's are not its own.
    if (!same) synth_bvh.clear();
    if (last_motion && last_motion->model_id != id) {
      last_motion.reset();
      motion_dropped = true;
    }
  }
  if (!persist) return;
  autosave([&](const std::filesystem::path& dir) {
    write_model_part(dir, text);
    if (motion_dropped) write_motion_part(dir, nullptr, "");
  });
  autosave_session();  // the model's name
}

void Session::add_clip(motion::Clip c) {
  std::lock_guard lock(state_mutex);
  ++clips_revision;
  auto it = std::find_if(clips.begin(), clips.end(), [&](const motion::Clip& o) { return o.name == c.name; });
  if (it != clips.end()) *it = std::move(c);
  else clips.push_back(std::move(c));
}

// A clip that cannot be trained with the clips already added is refused
// when it is added, not at Train (the dataset's own check, so the message
// names the first difference).
void Session::check_clip_fits(const motion::Clip& c) {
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

std::vector<std::optional<motion::ClipSelection>> Session::clip_selections(const json& body, json& echo) {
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
    motion::ClipSelection sel{static_cast<int>(b), std::nullopt};
    if (e != -1) sel.end = static_cast<int>(e);  // the API's -1: to the end
    out[static_cast<std::size_t>(it - clips.begin())] = sel;
    echo[name] = {b, e};
  }
  return out;
}

// The job thread's locking: the thread signals its end (state done,
// cancelled or failed) in one last locked block and never takes job.m
// again, and the previous thread is moved out under the lock and joined
// outside it; joining under job.m deadlocked when a job was started just as
// the previous one ended.
int Session::start_job(const TrainSettings& s, json settings) {
  std::vector<motion::Clip> snapshot;
  {
    std::lock_guard lock(state_mutex);
    snapshot = clips;
  }
  if (snapshot.empty()) http_fail(409, "no clips to train on: upload BVH clips (POST /api/clips) or load the samples");
  std::thread finished;  // the previous job's thread: it has signalled its end
  int id = 0;
  {
    std::lock_guard lock(job.m);
    if (job_stopping) http_fail(503, "the studio is shutting down");
    if (job.state == "running") http_fail(409, "a training job is already running (cancel it first)");
    finished = std::move(job_thread);
    id = ++job.id;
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
    try {
      job_thread = std::thread([this, s, clips = std::move(snapshot)] { run_job(clips, s); });
    } catch (const std::system_error& e) {  // no thread to be had: the job ends at once
      job.state = "failed";
      job.error = fmt::format("could not start the training thread: {}", e.what());
      job.ended += 1;
    }
  }
  if (finished.joinable()) finished.join();
  return id;
}

void Session::run_job(const std::vector<motion::Clip>& clips_in, const TrainSettings& s) {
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
  // The job's outcome, written to `job` in the one block at the end.
  std::string state, error;
  bool load = false;
  std::shared_ptr<model::PoseModel> partial;
  std::string name;
  try {
    model::PoseModel m = train_studio_model(clips_in, s, callback, &job.cancel, warn);
    for (const auto& c : clips_in) name += (name.empty() ? "" : "+") + c.name;
    // A cancelled job keeps the previous model unless the user asked for
    // the partial one (or there is no previous model).
    bool cancelled = false, keep_partial = false;
    {
      std::lock_guard lock(job.m);
      cancelled = job.cancel;
      keep_partial = job.keep_partial;
    }
    load = !cancelled || keep_partial || !current();
    if (load) set_model(std::move(m), name);
    else partial = std::make_shared<model::PoseModel>(std::move(m));
    state = cancelled ? "cancelled" : "done";
  } catch (const std::bad_alloc&) {
    // The estimate refuses what will not fit; this is one that missed (the
    // memory went elsewhere meanwhile): a message, not "std::bad_alloc".
    state = "failed";
    error = "out of memory: training needed more memory than this machine, its RLIMIT_AS or its cgroup allows; "
            "train fewer frames (a frame range, a lower rate, fewer clips) or the sparse model";
  } catch (const std::exception& e) {
    state = "failed";
    error = e.what();
  } catch (...) {
    state = "failed";
    error = "training stopped on an unknown error";
  }
  // The end: after this block the thread touches nothing of the session (it
  // may be joined by a start_job or stop_job holding no lock).
  std::lock_guard lock(job.m);
  if (state == "failed") {
    if (job.cancel) state = "cancelled";
    job.error = error;
  } else {
    job.model_ready = load;
    if (partial) {
      job.partial = std::move(partial);
      job.settings["name"] = name;
    }
    if (state == "cancelled") {
      job.message = load ? fmt::format("stopped at iteration {}; the model so far is loaded", job.iteration)
                         : fmt::format("stopped at iteration {}; the previous model is kept "
                                       "(POST /api/train/partial loads the partial one)", job.iteration);
    } else {
      job.message = fmt::format("{} iterations", job.iteration);
    }
  }
  job.state = state;
  job.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count();
  job.ended += 1;
}

void Session::stop_job() {
  std::thread t;
  {
    std::lock_guard lock(job.m);
    job_stopping = true;  // no job starts after this one
    job.cancel = true;
    t = std::move(job_thread);
  }
  if (t.joinable()) t.join();
}

}  // namespace posemap::app::studio
