// The studio server's state: the current model with its caches, the clips
// in memory, generated motions, and the one background training job.  The
// routes (server_routes_*.cpp) read and change it; every member a route
// touches from several threads is guarded as its comment says.
#pragma once

#include "app/server_params.h"  // first: Eigen before httplib

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/project_file.h"
#include "app/server.h"
#include "gp/optimizer.h"
#include "gp/sgplvm.h"
#include "maps/map_spec.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "model/pose_model.h"
#include "model/train_plan.h"
#include "motion/dataset.h"
#include "motion/encoding.h"

namespace posemap::app::studio {

// Motions longer than this are refused (before synthesis when the tempo is fixed).
inline constexpr std::size_t kMaxSynthFrames = 20000;
// Grid pose sets kept per model (least recently used dropped): one at
// G = 512 is G² poses, a few hundred MB; without a bound sweeping G took the
// server from 0.4 to 3 GB.
inline constexpr std::size_t kGridCacheEntries = 3;

// One loaded model: what the page needs about it (`summary`, GET /api/model)
// and its grid pose sets and pose maps, computed on first use.
struct ModelState {
  model::PoseModel model;
  std::string name;
  maps::Parts parts;
  maps::LatentBox box;
  json summary;
  std::vector<double> point_heights;

  std::mutex cache_mutex;  // guards the caches below (held while computing them)
  // Keyed by grid size and whether the heading is kept.
  std::list<std::pair<std::pair<int, bool>, std::shared_ptr<const maps::GridPoses>>> grid_poses;  // newest first
  std::list<std::pair<std::string, std::shared_ptr<const maps::PoseMaps>>> maps_cache;  // newest first

  ModelState(model::PoseModel m, std::string n);

  std::shared_ptr<const maps::GridPoses> poses(int grid, bool keep_heading = false);
  std::size_t cached_grids();
  // maps::compute_maps on the cached grid poses, with this model's parts.
  std::shared_ptr<const maps::PoseMaps> pose_maps(maps::MapSpec spec);
};

struct TrainSettings {
  int every = 1;
  motion::EncodingKind encoding = model::kDefaultEncoding;
  int iterations = model::kDefaultIterations;
  gp::OptimizerKind optimizer = gp::OptimizerKind::Auto;
  bool back_constraints = model::kDefaultBackConstraints;
  gp::DynamicsOptions dynamics;  // GPDM on the clips' trajectories (dense model only)
  std::vector<std::optional<motion::ClipSelection>> selections;  // per clip of the snapshot
};

// The training pipeline (model::train_pose_model) on clips in memory, with the
// studio's limits on the dataset.
model::PoseModel train_studio_model(const std::vector<motion::Clip>& clips, const TrainSettings& s,
                                    const gp::IterationCallback& callback, const std::atomic<bool>* stop,
                                    const gp::WarningSink& warn);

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
  bool keep_partial = false;                  // Cancel: load the partial model
  std::shared_ptr<model::PoseModel> partial;  // a cancelled job's model, not loaded
  int ended = 0;  // jobs that have left "running" (done, cancelled or failed); id - ended is 0 or 1
};

// The newest generated motion, kept (and autosaved) so a reload or a
// restart brings it back: its synthesis document (with positions), BVH and
// the id of the model it was made on.
struct LastMotion {
  int id = 0;
  std::string model_id;
  json doc;
  std::string bvh;
};

struct Session {
  ServerOptions options;

  std::mutex state_mutex;  // guards model, clips, synth results
  std::shared_ptr<ModelState> model;
  std::vector<motion::Clip> clips;
  std::map<int, std::string> synth_bvh;  // id -> BVH text (the newest few)
  int next_synth = 1;
  int model_revision = 0;  // +1 per model change: pages poll /api/status for it
  int clips_revision = 0;  // +1 per clip change
  json page_session;        // the page's work (POST /api/session), null until one is saved
  std::optional<LastMotion> last_motion;
  std::string autosave_error;  // the last state-folder write that failed ("" when the last one worked)

  // The state folder (options.state_dir; serve --state): every change of
  // the model, the page's session and the last motion is written there
  // (server_state.cpp), one writer at a time.
  std::mutex io_mutex;

  // The job, its thread (moved only with job.m held, joined only without
  // it: see start_job) and, once stop_job has run, the refusal of new jobs;
  // job_thread and job_stopping are guarded by job.m.
  Job job;
  std::thread job_thread;
  bool job_stopping = false;

  explicit Session(ServerOptions o) : options(std::move(o)) {}

  std::shared_ptr<ModelState> current();
  // The current model, or a 409 naming how to get one.
  std::shared_ptr<ModelState> require_model();
  // ?grid=G within 2..max_grid.
  int grid_param(const httplib::Request& req, int fallback = 100) const;
  // The maps a request asks for: ?base=&grid=&levels=&normalize=&keep_heading=
  // (GET), or the same fields of a JSON body; base pose specs that would read
  // server files are refused.
  maps::MapSpec map_spec(const httplib::Request& req) const;
  maps::MapSpec map_spec(const json& body) const;

  json clips_json() const;  // call with state_mutex held
  json job_json(std::size_t since);

  // The model's id is the content hash of its file text; `persist` writes
  // it to the state folder (not when it was just read from there).
  void set_model(model::PoseModel m, std::string name, bool persist = true);
  // The page's work, checked (400 naming the field) and autosaved.
  void set_page_session(json session);
  // Keeps a new motion as the last one (and autosaves it).
  void set_last_motion(LastMotion m);
  // The model, session, clips' names and last motion (GET /api/project).
  Project project();
  // Opens a project (POST /api/project, serve --project, the state folder
  // at start): its model (when it has one), session and, when it was made
  // on that model, its motion under a new id.  `persist`: write the parts
  // to the state folder.
  void open_project(const Project& p, bool persist);
  // StudioServer::restore_state: the state folder's parts, opened.
  std::string restore_state(bool with_model);
  void add_clip(motion::Clip c);  // replaces a clip of the same name
  // A clip that cannot be trained with the clips already added is refused
  // when it is added, not at Train.
  void check_clip_fits(const motion::Clip& c);
  // "frames": {"CLIP": [begin, end]} (0-based, end exclusive, -1 = to the end);
  // `echo` receives the ranges as accepted.
  std::vector<std::optional<motion::ClipSelection>> clip_selections(const json& body, json& echo);

  // Starts training on a snapshot of the clips (409 when a job runs, 503
  // after stop_job), joins the previous job's thread and returns the new
  // job's id.
  int start_job(const TrainSettings& s, json settings);
  // Cancels a running job, joins its thread and refuses new jobs (shutdown).
  void stop_job();

 private:
  // Runs `write(options.state_dir)` under io_mutex when there is a state
  // folder; a failure is kept in autosave_error and said once on stderr,
  // never thrown (the work in memory stays; the page shows the error).
  void autosave(const std::function<void(const std::filesystem::path&)>& write);
  void autosave_session();
  void run_job(const std::vector<motion::Clip>& clips_in, const TrainSettings& s);
};

}  // namespace posemap::app::studio
