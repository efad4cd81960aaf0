// posemap serve: the studio (web/ front end + JSON API, docs/api.md).
#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "app/commands.h"
#include "app/server.h"
#include "app/web_assets.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "motion/bvh.h"

namespace posemap::app {

namespace {

std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int) { g_interrupted = true; }

bool is_bvh(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".bvh";
}

}  // namespace

void add_serve_command(CLI::App& app) {
  struct Opts {
    std::vector<std::string> inputs;
    bool samples = false;
    std::string host = "127.0.0.1";
    int port = 8080;
    bool open = false;
    bool quiet = false;
    std::vector<std::string> allow_hosts;
  };
  auto opts = std::make_shared<Opts>();
  auto* cmd = app.add_subcommand(
      "serve",
      "Start the studio: an interactive page (latent picture, pose maps, queries, synthesis) served from this "
      "program; open the printed URL in a browser.");
  cmd->add_option("inputs", opts->inputs, "A model file to open, or BVH clips to train on (MODEL | CLIP.bvh ...)");
  cmd->add_flag("--samples", opts->samples, "Load the built-in sample clips (walk, jump down, ladder climb)");
  cmd->add_option("--host", opts->host, "Address to listen on (default 127.0.0.1: this machine only)");
  cmd->add_option("--port", opts->port, "TCP port (0: any free port)")->check(CLI::Range(0, 65535));
  cmd->add_flag("--open", opts->open, "Open the page in the default browser (xdg-open)");
  cmd->add_flag("--quiet", opts->quiet, "Do not log requests");
  cmd->add_option("--allow-host", opts->allow_hosts,
                  "Also answer requests addressed to this host name (besides localhost, IP addresses, --host and "
                  "this machine's name; others are refused against DNS rebinding); repeatable");
  cmd->callback([opts] {
    // The studio may save over a file it read (a model it opened).
    set_input_tracking(false);
    ServerOptions so;
    so.host = opts->host;
    so.port = opts->port;
    so.quiet = opts->quiet;
    so.allowed_hosts = opts->allow_hosts;
    StudioServer server(so);
    std::vector<std::string> bvhs, models;
    for (const auto& in : opts->inputs) (is_bvh(in) ? bvhs : models).push_back(in);
    if (models.size() > 1) fail("serve takes one model file, got {}", models.size());
    if (!models.empty() && (!bvhs.empty() || opts->samples)) {
      fail("give either a model file or BVH clips / --samples, not both");
    }
    if (!models.empty()) {
      server.set_model(model::PoseModel::load(models[0]), std::filesystem::path(models[0]).stem().string());
    }
    for (const auto& b : bvhs) {
      motion::Clip c = motion::read_bvh(b);
      c.name = std::filesystem::path(b).stem().string();
      server.add_clip(std::move(c));
    }
    if (opts->samples) server.add_sample_clips();
    server.bind();
    const std::string url = server.url();
    fmt::print("posemap studio: {}\n", url);
    if (web_assets().empty()) {
      fmt::print("note: the front end was not built into this binary (run `npm ci && npm run build` in web/, "
                 "then rebuild); the JSON API still works\n");
    }
    if (opts->host != "127.0.0.1" && opts->host != "localhost" && opts->host != "::1") {
      fmt::print("warning: listening on {}: other machines can reach the studio\n", opts->host);
    }
    fmt::print("press Ctrl-C to stop\n");
    std::fflush(stdout);
    if (opts->open) {
      const std::string command = fmt::format("xdg-open '{}' >/dev/null 2>&1 &", url);
      if (std::system(command.c_str()) != 0) fmt::print("could not open a browser; open {} yourself\n", url);
    }
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    std::thread watcher([&server] {
      while (!g_interrupted) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      server.stop();
    });
    server.listen();
    g_interrupted = true;
    watcher.join();
    fmt::print("posemap studio stopped\n");
  });
}

}  // namespace posemap::app
