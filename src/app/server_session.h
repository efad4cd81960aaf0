// The studio server's state: the current model with its caches, the clips
// in memory, generated motions, and the one background training job.  The
// routes (server_routes_*.cpp) read and change it; every member a route
// touches from several threads is guarded as its comment says.
#pragma once

#include "app/server_params.h"  // first: Eigen before httplib

#include <atomic>
#include <chrono>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/server.h"
#include "gp/optimizer.h"
#include "gp/sgplvm.h"
#include "maps/map_spec.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "model/pose_model.h"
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
  motion::EncodingKind encoding = motion::EncodingKind::Paper;
  int iterations = 300;
  gp::OptimizerKind optimizer = gp::OptimizerKind::Auto;
  bool back_constraints = false;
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

struct Session {
  ServerOptions options;

  std::mutex state_mutex;  // guards model, clips, synth results
  std::shared_ptr<ModelState> model;
  std::vector<motion::Clip> clips;
  std::map<int, std::string> synth_bvh;  // id -> BVH text (the newest few)
  int next_synth = 1;
  int model_revision = 0;  // +1 per model change: pages poll /api/status for it
  int clips_revision = 0;  // +1 per clip change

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

  void set_model(model::PoseModel m, std::string name);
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
  void run_job(const std::vector<motion::Clip>& clips_in, const TrainSettings& s);
};

}  // namespace posemap::app::studio
