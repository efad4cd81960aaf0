// The studio's HTTP server (`posemap serve`): the embedded front end and the
// JSON API of docs/api.md over one pose model, plus clips and one background
// training job.  An asynchronous transport (server_http.h) holds the
// connections and runs the routes on a worker pool; the model is swapped
// atomically (readers keep the one they started with).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "model/pose_model.h"
#include "motion/skeleton.h"

namespace posemap::app {

// Every cap is stated in `serve --help` and docs/api.md "Limits".
struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                          // 0: any free port
  std::size_t max_body = 64 * 1024 * 1024;  // request bodies (BVH uploads, model files)
  std::size_t max_json_body = 1024 * 1024;  // bodies of the JSON routes (parsed into a tree ~20 x their size)
  std::size_t max_bodies = 256 * 1024 * 1024;  // bodies being read or handled at once
  std::size_t max_header = 32 * 1024;          // request line and headers
  std::size_t max_connections = 4096;          // open connections
  std::size_t max_clips = 100;                 // clips in memory
  std::size_t max_clip_bytes = 512ull << 20;   // the clips' frames in memory (8 bytes a value)
  std::size_t max_model_bytes = 1ull << 30;    // a model's memory once loaded (estimated before parsing)
  int max_grid = 512;                          // largest G of any grid request
  bool quiet = false;                          // no request log on stderr
  bool token = true;                           // require the per-run access token (serve --no-token: false)
  std::string fixed_token;                     // the token to use ($POSEMAP_TOKEN); empty: a new random one
  std::vector<std::string> allowed_hosts;      // Host names admitted besides loopback/IP literals
  std::filesystem::path state_dir;             // autosave folder (serve --state); empty: none
};

class StudioServer {
 public:
  explicit StudioServer(ServerOptions options = {});
  ~StudioServer();
  StudioServer(const StudioServer&) = delete;
  StudioServer& operator=(const StudioServer&) = delete;

  void set_model(model::PoseModel model, std::string name = "model");
  void add_clip(motion::Clip clip);  // replaces a clip of the same name
  void add_sample_clips();           // the built-in samples
  // Restores what options.state_dir holds (project_file.h): its model unless
  // `with_model` is false (a model given on the command line wins), the
  // page's session, and the last motion when it was made on the model then
  // current.  Returns what was restored, in words ("" for nothing); throws
  // Error naming a file that cannot be read.
  std::string restore_state(bool with_model);
  // Opens a project file's parts (serve --project), autosaved as they come;
  // returns what it held, in words.
  std::string open_project_text(const std::string& text, const std::string& name);

  // Binds the socket; returns the bound port.  Throws Error when it cannot.
  int bind();
  // Serves until stop() (call bind() first).
  void listen();
  // bind() + listen() on a background thread; returns the port.
  int start();
  // Stops serving, cancels a running training job, joins the threads.
  void stop();

  int port() const;
  // Grid pose sets cached for the current model (bounded, least recently used).
  std::size_t cached_grids() const;
  // The page's address, with ?token=... when the token is required.
  std::string url() const;
  // The access token ("" with --no-token): clients send it as
  // Authorization: Bearer TOKEN or X-Posemap-Token (the page keeps a cookie).
  const std::string& token() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The built-in sample clips (the paper's walk, jump down and ladder climb).
std::vector<motion::Clip> builtin_sample_clips();

}  // namespace posemap::app
