// The studio's HTTP server (`posemap serve`): the embedded front end and the
// JSON API of docs/api.md over one pose model, plus clips and one background
// training job.  cpp-httplib serves requests concurrently on a thread pool;
// the model is swapped atomically (readers keep the one they started with).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "model/pose_model.h"
#include "motion/skeleton.h"

namespace posemap::app {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                          // 0: any free port
  std::size_t max_body = 64 * 1024 * 1024;  // request bodies (BVH uploads, model files)
  int max_grid = 512;                       // largest G of any grid request
  bool quiet = false;                       // no request log on stderr
  std::vector<std::string> allowed_hosts;   // Host names admitted besides loopback/IP literals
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
  std::string url() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The built-in sample clips (the paper's walk, jump down and ladder climb).
std::vector<motion::Clip> builtin_sample_clips();

}  // namespace posemap::app
