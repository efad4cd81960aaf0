// posemap synth MODEL --key SPEC --key SPEC ... -o OUT.bvh: a new motion
// through key points in latent space (method.md §6).
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app/commands.h"
#include "base/error.h"
#include "gp/pose_model.h"
#include "maps/parts.h"
#include "maps/query.h"
#include "motion/bvh.h"
#include "synth/synth.h"

namespace posemap::app {
namespace {

struct SynthArgs {
  std::string model;
  std::vector<std::string> keys;
  std::string output;
  std::string path = "linear";
  int frames_per_segment = 30;
  std::string tempo;
  bool smooth = false;
  bool json = false;
  std::string picture;
  // Query keys.
  std::string base{maps::kDefaultBase};
  int levels = maps::kDefaultLevels;
  std::string threshold{maps::kDefaultThreshold};
  int grid = maps::kDefaultGrid;
  std::string parts;
  bool keep_heading = false;
  bool nearest = false;
  std::string normalize{maps::kDefaultNormalization};
};

void run_synth(const SynthArgs& a, bool frames_given) {
  gp::PoseModel model = gp::PoseModel::load(a.model);
  model.require_motion("motion synthesis");
  if (a.keys.size() < 2) fail("give at least two --key options (a start and an end); got {}", a.keys.size());
  std::vector<synth::KeySpec> specs;
  for (const auto& k : a.keys) specs.push_back(synth::parse_key_spec(k));
  synth::QueryContext ctx;
  ctx.base = a.base;
  ctx.levels = a.levels;
  ctx.threshold = maps::parse_threshold(a.threshold);
  ctx.grid = a.grid;
  ctx.keep_heading = a.keep_heading;
  ctx.nearest = a.nearest;
  ctx.normalization = maps::parse_normalization(a.normalize);
  if (!a.parts.empty()) ctx.parts = maps::load_parts(model.skeleton(), a.parts);
  synth::SynthOptions o;
  o.path = synth::parse_path_kind(a.path);
  o.frames_per_segment = a.frames_per_segment;
  if (!a.tempo.empty()) {
    if (a.tempo != "data") fail("--tempo '{}': the only tempo is 'data'", a.tempo);
    if (frames_given) fail("give either --frames-per-segment or --tempo data, not both");
    o.tempo_data = true;
  }
  o.smooth = a.smooth;
  o.grid = a.grid;
  std::vector<synth::ResolvedKey> keys = synth::resolve_keys(model, specs, ctx);
  synth::SynthResult r = synth::synthesize(model, keys, o);
  r.clip.name = std::filesystem::path(a.output).stem().string();
  motion::write_bvh(a.output, r.clip);
  if (!a.picture.empty()) synth::render_path_picture(model, r).write_png(a.picture);
  if (a.json) {
    nlohmann::json j = synth::synth_to_json(r, o);
    j["output"] = a.output;
    if (!a.picture.empty()) j["picture"] = a.picture;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::string out = fmt::format("wrote {}: {} frames at {:.4g} s ({:.2f} s), {} path through {} keys\n", a.output,
                                r.clip.frame_count(), r.clip.frame_time, r.clip.frame_count() * r.clip.frame_time,
                                a.path, keys.size());
  for (size_t k = 0; k < keys.size(); ++k)
    out += fmt::format("  key {} at frame {:>4}: {}\n", k + 1, r.key_frames[k], keys[k].description);
  out += fmt::format("mean h along the path {:.5g} (straight segments: {:.5g}); latent length {:.4g}, {:.4g} per frame\n",
                     r.mean_height, r.straight_mean_height, r.latent_length, r.tempo);
  if (!a.picture.empty()) out += fmt::format("wrote {}: the path over the latent picture\n", a.picture);
  std::fputs(out.c_str(), stdout);
}

}  // namespace

void add_synth_command(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  auto* cmd = app.add_subcommand("synth", "Synthesise a BVH motion through key points in latent space");
  cmd->add_option("model", args->model, "Model file")->required();
  cmd->add_option("--key", args->keys,
                  "Key point, in order (repeat): x:X,Y, frame:CLIP:INDEX, query:LABELS[@RANK] or pose:FILE.bvh:FRAME")
      ->required();
  cmd->add_option("-o,--output", args->output, "BVH to write")->required();
  cmd->add_option("--path", args->path, "linear (straight segments) or confident (stays where h is high)")
      ->capture_default_str();
  auto* fps = cmd->add_option("--frames-per-segment", args->frames_per_segment, "Frames from one key to the next")
                  ->capture_default_str();
  cmd->add_option("--tempo", args->tempo, "data: space frames by the latent speed of the training clips near the path");
  cmd->add_flag("--smooth", args->smooth, "Smooth the path through the keys (Catmull-Rom / extra smoothing)");
  cmd->add_flag("--json", args->json, "Print the latent path and per-frame h(x) as JSON");
  cmd->add_option("--picture", args->picture, "Also draw the path over the latent picture (PNG)");
  cmd->add_option("--base", args->base, "Query keys: base pose")->capture_default_str();
  cmd->add_option("--levels", args->levels, "Query keys: number of levels")->capture_default_str();
  cmd->add_option("--threshold", args->threshold, "Query keys: height threshold (number, pP or none)")->capture_default_str();
  cmd->add_option("--grid", args->grid, "Grid of the queries and of the confident path")->capture_default_str();
  cmd->add_option("--parts", args->parts, "Query keys: body-part override (JSON)");
  cmd->add_flag("--keep-heading", args->keep_heading, "Query keys: keep the root's heading");
  cmd->add_flag("--nearest", args->nearest, "Query keys: when a query has no answer, use its nearest match");
  cmd->add_option("--normalize", args->normalize, "Query keys: level scale, balanced (quantiles of the captured poses) or eq. (10) over the grid, confident cells or the training poses (balanced|grid|confident|data)")
      ->capture_default_str();
  cmd->callback([args, fps] { run_synth(*args, fps->count() > 0); });
}

}  // namespace posemap::app
