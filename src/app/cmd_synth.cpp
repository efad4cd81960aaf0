// posemap synth MODEL --key SPEC --key SPEC ... -o OUT.bvh: a new motion
// through key points in latent space (method.md §6).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "app/cli_options.h"
#include "app/commands.h"
#include "app/gltf_export.h"
#include "app/map_args.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "maps/query.h"
#include "motion/bvh.h"
#include "synth/continuation.h"
#include "synth/synth.h"

namespace posemap::app {
namespace {

struct SynthArgs {
  std::string model;
  std::vector<std::string> keys;
  std::string output;
  std::string source = synth::source_name(synth::kDefaultSource);
  double blend = synth::kDefaultBlendSeconds;
  std::string path = synth::path_kind_name(synth::kDefaultPath);
  int frames_per_segment = synth::kDefaultFramesPerSegment;
  std::string tempo;
  std::vector<double> seconds;
  double duration = 0;
  double fps = 0;
  bool no_foot_lock = false;
  bool exact_timing = false;
  double min_height = std::numeric_limits<double>::quiet_NaN();
  bool smooth = false;
  bool json = false;
  double continue_seconds = 0;  // > 0: continue from the one key by the dynamics
  std::string picture;
  // Query keys (and --grid: the confident path's grid too).
  MapArgs map;
  std::string threshold{maps::kDefaultThreshold};
  bool nearest = true;  // the query defaults of CLI, API and page
};

// The text `synth` prints without --json.
std::string summary(const SynthArgs& a, const model::PoseModel& model, const synth::SynthResult& r,
                    const std::vector<synth::ResolvedKey>& keys, const synth::SynthOptions& o, bool cont) {
  const bool captured = o.source == synth::Source::Captured;
  std::string out = fmt::format("wrote {}: {} frames at {:.4g} s ({:.4g} fps, {:.2f} s), {} path through {} keys\n", a.output,
                                r.clip.frame_count(), r.clip.frame_time, 1.0 / r.clip.frame_time,
                                (r.clip.frame_count() - 1) * r.clip.frame_time, a.path, keys.size());
  const double cm = r.metrics ? r.metrics->figure.cm_per_unit : 1.0;
  if (captured) {
    out += fmt::format("  from captured frames: {} jump(s) between them, each blended over up to {:.3g} s\n",
                       r.transitions.size(), o.blend_seconds);
    for (auto [f0, f1] : r.model_spans)
      out += fmt::format("  frames {}-{}: no captured frame near the path; the model's poses (GP mean) play there\n", f0, f1);
    for (size_t k = 0; k < keys.size(); ++k)
      out += fmt::format("  key {} at frame {:>4}: {}: {} ({:.3g} cm from its pose){}\n", k + 1, r.key_frames[k],
                         keys[k].description, r.key_reached[k], r.key_error_cm[k],
                         r.key_approximate[k] ? " [approximate]" : "");
    for (size_t k = 0; k < r.segment_captured_seconds.size(); ++k)
      if (!std::isnan(r.segment_captured_seconds[k]))
        out += fmt::format("  segment {}: {:.3g} s (captured between the two frames: {:.3g} s)\n", k + 1,
                           r.segment_seconds[k], r.segment_captured_seconds[k]);
  } else if (cont) {
    out += fmt::format("  from {}, continued by {} steps of the order-{} dynamics' mean, at the training clips' pace\n",
                       keys.front().description, keys.size() - 1, model.gp().dynamics()->order());
    const double took = (r.clip.frame_count() - 1) * r.clip.frame_time;
    if (std::abs(took - a.continue_seconds) > 0.25)
      out += fmt::format("  the motion lasts {:.2f} s of the {:.4g} s asked (the dynamics' steps from there are uneven, or "
                         "they settle)\n", took, a.continue_seconds);
  }
  for (size_t k = 0; k < (cont || captured ? 0 : keys.size()); ++k)
    out += fmt::format("  key {} at frame {:>4}: {}{}\n", k + 1, r.key_frames[k], keys[k].description,
                       r.key_change[k] > 0 ? fmt::format(" (foot lock moved it by up to {:.3g} cm)", r.key_change[k] * cm) : "");
  if (!captured)
    out += fmt::format("retiming: joints held under {:.4g} cm/s, the root under {:.4g} deg/s (the training clips' range)",
                       r.speed_limit * cm, r.turn_limit);
  if (!captured && !o.tempo_data && r.over_range > 1.0 + 1e-6) {
    std::vector<std::string> need, slowed;
    for (size_t k = 0; k < r.segment_need_seconds.size(); ++k) {
      need.push_back(fmt::format("{:.3g}", r.segment_need_seconds[k]));
      if (r.slowed[k]) slowed.push_back(fmt::format("{} ({:.3g} s instead of {:.3g})", k + 1, r.segment_seconds[k],
                                                    r.segment_asked_seconds[k]));
    }
    out += fmt::format("\n  the timing asked for is {:.3g} x faster than that allows (the segments need {} s); ", r.over_range,
                       fmt::join(need, ", "));
    out += o.exact_timing ? "kept as asked (--exact-timing)\n"
                          : fmt::format("slowed segment(s) {} to it (--exact-timing keeps the timing asked)\n",
                                        fmt::join(slowed, ", "));
  } else if (!captured) {
    out += "\n";
  }
  if (r.foot_lock)
    out += fmt::format("foot lock: root anchored to the feet in contact (shifted by up to {:.3g} cm); ", r.root_anchor_shift * cm) +
           fmt::format("{} locked leg-frames, {} out of reach, root lifted by up to {:.3g} cm\n",
                       r.lock.locked_frames, r.lock.unreachable, r.lock.root_lift_max * cm);
  if (!std::isnan(r.height_floor)) {
    out += fmt::format("confident path: h(x) >= {:.5g} wanted; lowest along the curve {:.5g}", r.height_floor, r.min_path_height);
    if (r.below_floor.empty()) out += " (kept)\n";
    for (size_t i = 0; i < r.below_floor.size(); ++i)
      out += fmt::format("{} below between frames {:.4g} and {:.4g}", i ? "," : "; not kept:", r.below_floor[i].first,
                         r.below_floor[i].second);
    if (!r.below_floor.empty()) out += "\n";
  }
  for (size_t k = 0; k < r.dynamics.size(); ++k)
    out += fmt::format("dynamics path, segment {}: {} steps of the dynamics, residual E = {:.4g} (the chord's: {:.4g})\n", k + 1,
                       r.dynamics[k].steps, r.dynamics[k].energy, r.dynamics[k].chord_energy);
  if (r.metrics) {
    out += "against the training clips (as captured) at the same frame time:\n";
    out += motion::metrics_table(*r.metrics);
  }
  out += fmt::format("mean h along the path {:.5g} (straight segments: {:.5g}); latent length {:.4g}, {:.4g} per frame\n",
                     r.mean_height, r.straight_mean_height, r.latent_length, r.tempo);
  if (!a.picture.empty()) out += fmt::format("wrote {}: the path over the latent picture\n", a.picture);
  return out;
}

void run_synth(const SynthArgs& a, bool frames_given) {
  model::PoseModel model = model::PoseModel::load(a.model);
  model.require_motion("motion synthesis");
  const bool cont = a.continue_seconds != 0;
  if (cont && a.keys.size() != 1)
    fail("--continue SECONDS continues from one --key by the model's dynamics; got {} keys", a.keys.size());
  if (!cont && a.keys.size() < 2)
    fail("give at least two --key options (a start and an end), or one with --continue SECONDS; got {}", a.keys.size());
  std::vector<synth::KeySpec> specs;
  for (const auto& k : a.keys) specs.push_back(synth::parse_key_spec(k));
  synth::check_latent_keys(model, specs);
  synth::QueryContext ctx;
  ctx.maps = a.map.spec(model);
  ctx.threshold = maps::parse_threshold(a.threshold);
  ctx.nearest = a.nearest;
  synth::SynthOptions o;
  o.source = synth::parse_source(a.source);
  if (!(a.blend > 0) || !std::isfinite(a.blend) || a.blend > 5)
    fail("--blend must be between 0 and 5 seconds (got {})", a.blend);
  o.blend_seconds = a.blend;
  o.path = synth::parse_path_kind(a.path);
  o.frames_per_segment = frames_given ? a.frames_per_segment : 0;
  int timings = (frames_given ? 1 : 0) + (!a.tempo.empty() ? 1 : 0) + (!a.seconds.empty() ? 1 : 0) + (a.duration > 0 ? 1 : 0);
  if (timings > 1) fail("give one of --frames-per-segment, --seconds, --duration and --tempo data, not both or more");
  if (cont && timings > 0)
    fail("--continue sets its own timing (the training clips' pace); leave out "
         "--frames-per-segment, --seconds, --duration and --tempo");
  if (!a.tempo.empty() && a.tempo != "data") fail("--tempo '{}': the only tempo is 'data'", a.tempo);
  // No timing given: the training clips' own tempo.
  o.tempo_data = !a.tempo.empty() || timings == 0;
  o.segment_seconds = a.seconds;
  o.duration = a.duration;
  if (a.fps < 0 || !std::isfinite(a.fps)) fail("--fps must be a positive number of frames per second (got {})", a.fps);
  o.frame_time = a.fps > 0 ? 1.0 / a.fps : synth::source_frame_time(model);
  o.foot_lock = !a.no_foot_lock;
  o.exact_timing = a.exact_timing;
  o.min_height = a.min_height;
  o.smooth = a.smooth;
  o.grid = a.map.grid;
  std::vector<synth::ResolvedKey> keys = synth::resolve_keys(model, specs, ctx);
  const bool captured = o.source == synth::Source::Captured;
  if (((cont && !captured) || o.path == synth::PathKind::Dynamics) && !model.gp().dynamics())
    fail("{} needs a model trained with dynamics (posemap train --dynamics 1 or 2); {} has none",
         cont ? "--continue with --source model" : "--path dynamics", a.model);

  synth::SynthResult r = cont ? synth::synthesize_continuation(model, keys.front(), a.continue_seconds, o)
                              : synth::synthesize(model, keys, o);
  if (cont) {
    keys = r.keys;
    o.path = synth::PathKind::Spline;  // as synthesize_continuation draws it
  }
  // A query key not met at the levels asked is not what was asked: say so.
  for (size_t k = 0; k < r.keys.size(); ++k) {
    const synth::ResolvedKey& key = r.keys[k];
    if (key.spec.kind != synth::KeySpec::Kind::Query) continue;
    if (captured && k < r.key_approximate.size() && r.key_approximate[k])
      print_note("warning: ", fmt::format("key '{}' is approximate: {}; {}", key.spec.text, key.description,
                                          r.key_reached[k]));
    else if (!captured && key.answer && key.answer->empty())
      print_note("warning: ", fmt::format("key '{}' has no exact answer; using its nearest match: {}", key.spec.text,
                                          key.description));
  }
  r.clip.name = std::filesystem::path(a.output).stem().string();
  // OUT.glb: binary glTF (posemap export's file), else BVH.
  if (is_glb_path(a.output)) write_file_atomic(a.output, clip_to_glb(r.clip));
  else motion::write_bvh(a.output, r.clip);
  if (!a.picture.empty()) synth::render_path_picture(model, r).write_png(a.picture);
  if (a.json) {
    nlohmann::json j = synth::synth_to_json(r, o);
    j["output"] = a.output;
    if (!a.picture.empty()) j["picture"] = a.picture;
    std::fprintf(a.output == "-" ? stderr : stdout, "%s\n", j.dump(2).c_str());  // -o -: the BVH is stdout
    return;
  }
  print_text(a.output == "-" ? stderr : stdout, summary(a, model, r, keys, o, cont));
}

}  // namespace

void add_synth_command(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  auto* cmd = app.add_subcommand("synth", "Synthesise a BVH motion through key points in latent space");
  cmd->add_option("model", args->model, "Model file")->required();
  cmd->add_option("--key", args->keys,
                  "Key point, in order (repeat; one with --continue): x:X,Y, frame:CLIP:INDEX, query:LABELS[@RANK] or pose:FILE.bvh:FRAME")
      ->required();
  cmd->add_option("-o,--output", args->output, "BVH to write (OUT.glb: binary glTF 2.0, as posemap export)")->required();
  cmd->add_option("--source", args->source,
                  "captured (the training clips' own frames along the path, at their captured timing and root motion, "
                  "jumps between clips blended; GP poses only where no captured frame is near) or model (the GP mean "
                  "f(x) along the path, the paper's method, with retiming and foot lock)")
      ->capture_default_str()
      ->check(CLI::IsMember({"captured", "model"}));
  cmd->add_option("--blend", args->blend, "Captured source: seconds over which a jump between captured frames is blended")
      ->capture_default_str()
      ->check(finite_number());
  cmd->add_option("--path", args->path,
                  "spline (a C² curve through the keys), linear (straight segments, the paper), confident (C², stays "
                  "where h is high) or dynamics (C², follows the mean prediction of the model's dynamics from key to "
                  "key; a model trained with --dynamics)")
      ->capture_default_str();
  auto* fps = cmd->add_option("--frames-per-segment", args->frames_per_segment, "Frames from one key to the next (a fixed tempo)")
                   ->capture_default_str();
  cmd->add_option("--seconds", args->seconds, "Seconds from one key to the next: one value for all segments, or one per segment")->check(finite_number());
  cmd->add_option("--duration", args->duration, "Seconds in all, split over the segments by the time each needs at the training clips' pace")->check(finite_number());
  cmd->add_flag("--exact-timing", args->exact_timing,
                "Model source: keep --frames-per-segment, --seconds or --duration even where it is faster than the "
                "training clips' range (by default such segments are slowed to it, and the output says so; the "
                "captured source always warps each segment evenly to the time asked)");
  cmd->add_option("--tempo", args->tempo,
                  "data: the training clips' pace (the default when no other timing is given): captured frames at their "
                  "captured timing, or, with --source model, frames spaced by the clips' latent speed near the path, "
                  "slowed where the joints or the root's turn would outrun the training clips");
  cmd->add_option("--continue", args->continue_seconds,
                  "With one --key: continue the motion from it for SECONDS: captured clips played on, cycle to "
                  "cycle (the captured source; no dynamics needed), or by the mean prediction of the model's "
                  "dynamics (--source model; a model trained with --dynamics 1 or 2)")
      ->check(finite_number());
  cmd->add_option("--fps", args->fps, "Output frame rate (default: the training clips' own)")->check(finite_number());
  cmd->add_flag("--no-foot-lock", args->no_foot_lock, "Do not lock feet: model source, in contact and clamped to the floor; captured source, the feet in "
                "contact while a jump is blended, and the blends clamped to the floor");
  cmd->add_option("--min-height", args->min_height,
                  "Confident path: the h(x) floor to keep (default: the lower of the training points' 10th percentile "
                  "and the lowest key, minus 5% of the range)");
  cmd->add_flag("--smooth", args->smooth, "With --path linear: the same as --path spline; confident: smoother");
  add_json_flag(cmd, args->json, "the latent path, per-frame h(x), the foot lock and the motion metrics");
  cmd->add_option("--picture", args->picture, "Also draw the path over the latent picture (PNG)");
  args->map.add_options(cmd, "Query keys (and the confident path's --grid): ", false);
  cmd->add_option("--threshold", args->threshold, "Query keys: height threshold (number, pP or none)")->capture_default_str();
  cmd->add_flag("--nearest,!--no-nearest", args->nearest,
                "Query keys: when a query has no exact answer, use its nearest match (the default, as in the studio; "
                "--no-nearest fails instead)");
  cmd->callback([args, fps] { run_synth(*args, fps->count() > 0); });
}

}  // namespace posemap::app
