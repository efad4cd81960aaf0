// posemap metrics CLIP.bvh [--reference TRAINING.bvh ...] [--json]: motion
// quality figures (motion/metrics.h), beside the reference clips' own at the
// clip's frame time: joint speed and the fastest joint per step, pops, root
// turn, foot contacts, foot slide under three contact rules, penetration,
// levitation, straight knees, root travel, bone drift and jerk.
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/error.h"
#include "motion/bvh.h"
#include "motion/metrics.h"

namespace posemap::app {
namespace {

struct MetricsArgs {
  std::string clip;
  std::vector<std::string> references;
  std::optional<double> floor;
  bool json = false;
  bool keep_tpose = false;
};

// A CMU MotionBuilder-friendly T-pose first frame is not motion.
motion::Clip read_motion(const std::string& path, bool keep_tpose) {
  motion::Clip c = motion::read_bvh(path);
  if (!keep_tpose && c.frame_count() > 1 && motion::first_frame_is_tpose(c)) {
    motion::FrameMatrix rest = c.frames.bottomRows(c.frame_count() - 1);
    c.frames = rest;
  }
  return c;
}

void run_metrics(const MetricsArgs& a) {
  motion::Clip clip = read_motion(a.clip, a.keep_tpose);
  std::vector<motion::Clip> refs;
  for (const auto& r : a.references) refs.push_back(read_motion(r, a.keep_tpose));
  motion::MetricsOptions o;
  o.floor = a.floor;
  motion::MetricsReport rep = motion::compare_motion(clip, refs, o);
  if (a.json) {
    nlohmann::json j = motion::metrics_to_json(rep);
    j["clip"] = a.clip;
    j["references"] = a.references;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::string out = fmt::format("{}{}\n", a.clip,
                                refs.empty() ? std::string()
                                             : fmt::format(" against {} reference clip(s) resampled to its frame time",
                                                           refs.size()));
  out += motion::metrics_table(rep);
  print_text(stdout, out);
}

}  // namespace

void add_metrics_command(CLI::App& app) {
  auto args = std::make_shared<MetricsArgs>();
  auto* cmd = app.add_subcommand(
      "metrics",
      "Motion quality: joint speed and the fastest joint per step, pops, root turn rate, foot contacts, foot slide "
      "(three contact rules), floor penetration, levitation, straight knees, root travel, bone drift, jerk");
  cmd->add_option("clip", args->clip, "BVH clip to measure")->required();
  cmd->add_option("--reference", args->references,
                  "Training clip(s) on the same skeleton: their figures at the clip's frame time, and the ratios; "
                  "pops are the clip's steps faster than their 99.9th percentile (repeat)");
  add_floor_option(cmd, args->floor,
                   "each reference's own lowest foot point, and the clip's own (not below the lowest reference's)");
  add_json_flag(cmd, args->json, "the figures");
  cmd->add_flag("--keep-tpose", args->keep_tpose, "Keep a detected reference T-pose first frame (dropped by default)");
  cmd->callback([args] { run_metrics(*args); });
}

}  // namespace posemap::app
