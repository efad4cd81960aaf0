// posemap render CLIP.bvh -o OUT.png [--frames A:B] [--every K] [--view
// side|front|top]: a filmstrip of stick figures (maps/filmstrip.h).
#include <fmt/format.h>

#include <charconv>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/error.h"
#include "motion/dataset.h"
#include "maps/filmstrip.h"
#include "maps/parts.h"
#include "motion/bvh.h"
#include "motion/metrics.h"

namespace posemap::app {
namespace {

struct RenderArgs {
  std::string clip;
  std::string output;
  std::string frames;
  int every = 0;
  std::string view = "side";
  int cell = 180;
  int columns = 10;
  std::optional<double> floor;
  std::string parts;
};

void run_render(const RenderArgs& a) {
  motion::Clip clip = motion::read_bvh(a.clip);
  const int n = clip.frame_count();
  if (n == 0) fail("{}: the clip has no frames", a.clip);
  int first = 0, last = n;  // [first, last)
  if (!a.frames.empty())
    std::tie(first, last) = motion::resolve_frame_range(motion::parse_frame_range(a.frames), n, "--frames " + a.frames);
  if (a.every < 0) fail("--every must be a positive whole number (got {})", a.every);
  if (a.cell < 60 || a.cell > 2000) fail("--cell must be between 60 and 2000 pixels (got {})", a.cell);
  if (a.columns < 1 || a.columns > 200) fail("--columns must be between 1 and 200 (got {})", a.columns);
  // Default: at most 12 poses.
  int every = a.every > 0 ? a.every : std::max(1, (last - first + 11) / 12);
  std::vector<int> picked;
  for (int f = first; f < last; f += every) picked.push_back(f);
  if (picked.size() > 400) fail("{} poses is too many for one picture (at most 400); raise --every", picked.size());
  maps::View view = maps::parse_view(a.view);
  maps::Parts parts = a.parts.empty() ? maps::assign_parts(clip.skeleton) : maps::load_parts(clip.skeleton, a.parts);
  motion::Figure fig = motion::analyse_figure({&clip});
  motion::Track track = motion::make_track(clip, fig.root);
  double floor = a.floor ? *a.floor : motion::lowest_foot_point(track, fig);
  if (!std::isfinite(floor)) floor = 0;
  auto contact = motion::detect_contacts(track, fig, floor);
  maps::FilmstripOptions o;
  o.view = view;
  o.cell = a.cell;
  o.columns = a.columns;
  o.floor = floor;
  motion::FrameMatrix poses(static_cast<Eigen::Index>(picked.size()), clip.skeleton.channel_count);
  o.contact.assign(contact.size(), {});
  for (size_t i = 0; i < picked.size(); ++i) {
    poses.row(static_cast<Eigen::Index>(i)) = clip.frames.row(picked[i]);
    o.labels.push_back(fmt::format("{} ({:.2f} s)", picked[i], picked[i] * clip.frame_time));
    for (size_t l = 0; l < contact.size(); ++l) o.contact[l].push_back(contact[l][static_cast<size_t>(picked[i])]);
  }
  o.title = fmt::format("{}: frames {}-{} every {}, {} view; dots = feet in contact", clip.name, first, last - 1, every, a.view);
  maps::render_poses(clip.skeleton, poses, parts, fig, o).write_png(a.output);
  print_text(stdout, fmt::format("wrote {}: {} poses of {} ({} view)\n", a.output, picked.size(), a.clip, a.view));
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand("render", "Draw a clip as a filmstrip of stick figures (PNG)");
  cmd->add_option("clip", args->clip, "BVH clip")->required();
  cmd->add_option("-o,--output", args->output, "PNG to write")->required();
  cmd->add_option("--frames", args->frames, "A:B frame range (0-based, B excluded, negative from the end)");
  cmd->add_option("--every", args->every, "Draw every K-th frame (default: at most 12 poses)");
  cmd->add_option("--view", args->view, "side, front or top")->capture_default_str();
  cmd->add_option("--cell", args->cell, "Height of one pose's cell in pixels")->capture_default_str();
  cmd->add_option("--columns", args->columns, "Poses per row")->capture_default_str();
  add_floor_option(cmd, args->floor, "the clip's lowest foot point");
  cmd->add_option("--parts", args->parts, "Body-part override (JSON) for the colours");
  cmd->callback([args] { run_render(*args); });
}

}  // namespace posemap::app
