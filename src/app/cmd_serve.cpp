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

#include <fcntl.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <unistd.h>

#include "app/commands.h"
#include "app/server.h"
#include "app/web_assets.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "base/terminal.h"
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

// Each connection is a file descriptor; the soft limit (often 1,024) would
// refuse connections long before the --max-connections cap.
void raise_open_file_limit() {
  rlimit r{};
  if (::getrlimit(RLIMIT_NOFILE, &r) == 0 && r.rlim_cur < r.rlim_max) {
    r.rlim_cur = r.rlim_max;
    ::setrlimit(RLIMIT_NOFILE, &r);
  }
}

// The caps of docs/api.md "Limits" (MiB on the command line), each
// answered with a JSON error.
struct LimitOptions {
  std::size_t body_mb, clips_mb, model_mb, bodies_mb, clips, connections;
  LimitOptions() {
    const ServerOptions d;
    body_mb = d.max_body >> 20;
    clips_mb = d.max_clip_bytes >> 20;
    model_mb = d.max_model_bytes >> 20;
    bodies_mb = d.max_bodies >> 20;
    clips = d.max_clips;
    connections = d.max_connections;
  }
  void apply(ServerOptions& o) const {
    o.max_body = body_mb << 20;
    o.max_clip_bytes = clips_mb << 20;
    o.max_model_bytes = model_mb << 20;
    o.max_bodies = bodies_mb << 20;
    o.max_clips = clips;
    o.max_connections = connections;
  }
};

void add_limit_options(CLI::App& cmd, LimitOptions& l) {
  const auto mb = CLI::Range(std::size_t{1}, std::size_t{1} << 20);
  cmd.add_option("--max-body-mb", l.body_mb, "Largest request body (a BVH or model upload), in MiB; larger: 413 before it is read")
      ->capture_default_str()->check(mb);
  cmd.add_option("--max-clips-mb", l.clips_mb, "Memory the clips may take (8 bytes a value), in MiB; beyond it an upload gets 413")
      ->capture_default_str()->check(mb);
  cmd.add_option("--max-model-mb", l.model_mb,
                 "Memory a model may take once loaded, in MiB, estimated from the file before it is parsed (a dense "
                 "model's N x N kernel); larger, or more than the machine has free: 413")
      ->capture_default_str()->check(mb);
  cmd.add_option("--max-bodies-mb", l.bodies_mb, "Request bodies being read or handled at once, in MiB; beyond it: 503, retry")
      ->capture_default_str()->check(mb);
  cmd.add_option("--max-clips", l.clips, "Clips in memory at once; one more: 413")
      ->capture_default_str()->check(CLI::Range(std::size_t{1}, std::size_t{100000}));
  cmd.add_option("--max-connections", l.connections,
                 "Open connections; one more is answered 503 and closed. Fixed caps: request line and headers 32 KiB "
                 "(431), a JSON body 1 MiB (413), a request's head within 20 s and a body at 256 KiB/s (else the "
                 "connection is closed), a POST without Content-Length or with a chunked body: 411")
      ->capture_default_str()->check(CLI::Range(std::size_t{16}, std::size_t{1000000}));
}

// Where the studio keeps its work by default: $XDG_STATE_HOME/posemap/studio,
// else ~/.local/state/posemap/studio (the XDG base directory rule); empty
// without either variable.
std::filesystem::path default_state_dir() {
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x == '/') return std::filesystem::path(x) / "posemap" / "studio";
  if (const char* h = std::getenv("HOME"); h && *h == '/')
    return std::filesystem::path(h) / ".local" / "state" / "posemap" / "studio";
  return {};
}

// Makes the state folder (0700: it holds the user's work) and takes its
// lock for this process's life, so two servers never write one folder; on
// failure, says why and returns false (the studio then runs without it).
bool open_state_dir(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    fmt::print(stderr, "warning: cannot make the state folder {} ({}); work is not autosaved\n", printable(dir.string()),
               ec ? ec.message() : "not a folder");
    return false;
  }
  std::filesystem::permissions(dir, std::filesystem::perms::owner_all, ec);
  const int fd = ::open((dir / "lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0 || ::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    fmt::print(stderr,
               "warning: another posemap serve uses the state folder {}; this one does not autosave "
               "(give it --state OTHER_FOLDER)\n",
               printable(dir.string()));
    if (fd >= 0) ::close(fd);
    return false;
  }
  return true;  // the descriptor stays open: the lock lasts until exit
}

// What `posemap serve` is given.
struct ServeOptions {
  std::vector<std::string> inputs;
  bool samples = false;
  std::string host = "127.0.0.1";
  int port = 8080;
  bool open = false;
  bool quiet = false;
  std::vector<std::string> allow_hosts;
  bool no_token = false;
  std::string state;
  bool no_state = false;
  std::string project;
  LimitOptions limits;
};

// The command line's inputs and the state folder's work, opened in order.
void open_inputs(StudioServer& server, const ServeOptions& o, const std::filesystem::path& state_dir) {
  std::vector<std::string> bvhs, models;
  for (const auto& in : o.inputs) (is_bvh(in) ? bvhs : models).push_back(in);
  if (models.size() > 1) fail("serve takes one model file, got {}", models.size());
  if (!models.empty() && (!bvhs.empty() || o.samples)) {
    fail("give either a model file or BVH clips / --samples, not both");
  }
  if (!o.project.empty() && !models.empty()) fail("give either --project or a model file, not both");
  // The state folder's work first (a model given next is then saved over
  // it, and keys placed on the other show as an older model's), unless a
  // project is opened instead; its model only when no model is given.
  if (!state_dir.empty() && o.project.empty()) {
    try {
      const std::string restored = server.restore_state(models.empty());
      if (!restored.empty()) fmt::print("restored {} from {}\n", restored, printable(state_dir.string()));
    } catch (const Error& e) {
      fmt::print(stderr, "warning: could not restore the work in {}: {}; starting afresh (it is overwritten at the "
                         "next change)\n", printable(state_dir.string()), e.what());
    }
  }
  if (!o.project.empty())
    fmt::print("opened {} from {}\n", server.open_project_text(read_file(o.project), o.project), printable(o.project));
  if (!models.empty()) {
    server.set_model(model::PoseModel::load(models[0]), std::filesystem::path(models[0]).stem().string());
  }
  for (const auto& b : bvhs) {
    motion::Clip c = motion::read_bvh(b);
    c.name = std::filesystem::path(b).stem().string();
    server.add_clip(std::move(c));
  }
  if (o.samples) server.add_sample_clips();
}

}  // namespace

void add_serve_command(CLI::App& app) {
  auto opts = std::make_shared<ServeOptions>();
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
  cmd->add_flag("--no-token", opts->no_token,
                "Do not require the access token. By default each run makes a secret token, prints it in the URL "
                "(http://127.0.0.1:PORT/?token=...) and refuses API requests without it (401), so other users and "
                "programs on this machine cannot drive the studio; use this only on a machine only you use. "
                "POSEMAP_TOKEN in the environment (32 to 256 of A-Z a-z 0-9 - _) is used as the token instead, "
                "so a page keeps working across restarts");
  cmd->add_option("--state", opts->state,
                  "Folder the studio autosaves its work to and restores it from at start: the model, the page's "
                  "session (keys, labels, base, settings) and the last motion (default $XDG_STATE_HOME/posemap/studio "
                  "or ~/.local/state/posemap/studio; one server per folder)");
  cmd->add_flag("--no-state", opts->no_state, "Keep nothing between runs (no state folder)");
  cmd->add_option("--project", opts->project,
                  "Open a project file (the studio's Save project, or posemap pack): its model, session and motion");
  add_limit_options(*cmd, opts->limits);
  cmd->callback([opts] {
    // The studio may save over a file it read (a model it opened).
    set_input_tracking(false);
    raise_open_file_limit();
    ServerOptions so;
    opts->limits.apply(so);
    so.token = !opts->no_token;
    // From the environment, not an option: a command line is visible to
    // every user of the machine (/proc/PID/cmdline), the environment is not.
    if (const char* t = std::getenv("POSEMAP_TOKEN"); t && *t && so.token) {
      so.fixed_token = t;
      const bool ok = so.fixed_token.size() >= 32 && so.fixed_token.size() <= 256 &&
                      so.fixed_token.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_") ==
                          std::string::npos;
      if (!ok) fail("POSEMAP_TOKEN must be 32 to 256 characters of A-Z a-z 0-9 - _ (unset it for a random token)");
    }
    so.host = opts->host;
    so.port = opts->port;
    so.quiet = opts->quiet;
    so.allowed_hosts = opts->allow_hosts;
    if (opts->no_state && !opts->state.empty()) fail("give either --state DIR or --no-state, not both");
    if (!opts->no_state) so.state_dir = opts->state.empty() ? default_state_dir() : std::filesystem::path(opts->state);
    if (!so.state_dir.empty() && !open_state_dir(so.state_dir)) so.state_dir.clear();
    StudioServer server(so);
    open_inputs(server, *opts, so.state_dir);
    server.bind();
    const std::string url = server.url();
    fmt::print("posemap studio: {}\n", url);
    if (!so.token) {
      fmt::print("warning: --no-token: any program or user on this machine can drive the studio\n");
    }
    if (web_assets().empty()) {
      fmt::print("note: the front end was not built into this binary (run `npm ci && npm run build` in web/, "
                 "then rebuild); the JSON API still works\n");
    }
    if (!so.state_dir.empty()) fmt::print("work is autosaved to {}\n", printable(so.state_dir.string()));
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
