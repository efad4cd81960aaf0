// posemap.synth and posemap.metrics: motion through key points (method.md
// §6, synth::resolve_keys + synth::synthesize, or synthesize_continuation)
// with the report of `posemap synth --json`, and the motion-quality figures
// of `posemap metrics --json` (motion::compare_motion).
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/error.h"
#include "bindings.h"
#include "maps/map_spec.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "maps/query.h"
#include "model/pose_model.h"
#include "motion/bvh.h"
#include "motion/metrics.h"
#include "synth/continuation.h"
#include "synth/synth.h"

namespace posemap::python {
namespace {

struct SynthArgs {
  std::vector<std::string> keys;
  std::string source = "captured";
  std::string path = "spline";
  std::optional<int> frames_per_segment;
  std::vector<double> seconds;
  double duration = 0;
  double fps = 0;
  double blend = 0.25;
  bool foot_lock = true;
  bool exact_timing = false;
  double min_height = std::numeric_limits<double>::quiet_NaN();
  bool smooth = false;
  double continue_seconds = 0;
  std::string name = "synth";
  maps::MapSpec spec;
  std::string threshold{maps::kDefaultThreshold};
  bool nearest = true;
};

synth::SynthOptions synth_options(const model::PoseModel& model, const SynthArgs& a, bool cont) {
  synth::SynthOptions o;
  o.source = synth::parse_source(a.source);
  if (!(a.blend > 0) || !std::isfinite(a.blend) || a.blend > 5) fail("blend must be between 0 and 5 seconds (got {})", a.blend);
  o.blend_seconds = a.blend;
  o.path = synth::parse_path_kind(a.path);
  o.frames_per_segment = a.frames_per_segment.value_or(0);  // 0: none given
  const int timings = (a.frames_per_segment ? 1 : 0) + (!a.seconds.empty() ? 1 : 0) + (a.duration > 0 ? 1 : 0);
  if (timings > 1) fail("give one of frames_per_segment, seconds and duration, not more");
  if (cont && timings > 0) fail("continue_seconds sets its own timing (the training clips' pace)");
  o.tempo_data = timings == 0;  // no timing given: the training clips' own tempo
  o.segment_seconds = a.seconds;
  o.duration = a.duration;
  if (a.fps < 0 || !std::isfinite(a.fps)) fail("fps must be a positive number of frames per second (got {})", a.fps);
  o.frame_time = a.fps > 0 ? 1.0 / a.fps : synth::source_frame_time(model);
  o.foot_lock = a.foot_lock;
  o.exact_timing = a.exact_timing;
  o.min_height = a.min_height;
  o.smooth = a.smooth;
  o.grid = a.spec.grid;
  return o;
}

py::tuple run_synth(const model::PoseModel& model, const SynthArgs& a) {
  model.require_motion("motion synthesis");
  const bool cont = a.continue_seconds != 0;
  if (cont && a.keys.size() != 1)
    fail("continue_seconds continues from one key by the model's dynamics; got {} keys", a.keys.size());
  if (!cont && a.keys.size() < 2) fail("give at least two keys (a start and an end); got {}", a.keys.size());
  std::vector<synth::KeySpec> specs;
  for (const auto& k : a.keys) specs.push_back(synth::parse_key_spec(k));
  synth::check_latent_keys(model, specs);
  synth::QueryContext ctx;
  ctx.maps = a.spec;
  ctx.threshold = maps::parse_threshold(a.threshold);
  ctx.nearest = a.nearest;
  synth::SynthOptions o = synth_options(model, a, cont);
  const bool captured = o.source == synth::Source::Captured;
  std::optional<synth::SynthResult> r;
  {
    py::gil_scoped_release release;
    std::vector<synth::ResolvedKey> keys = synth::resolve_keys(model, specs, ctx);
    if (((cont && !captured) || o.path == synth::PathKind::Dynamics) && !model.gp().dynamics())
      fail("{} needs a model trained with dynamics (train(..., dynamics='1' or '2'))",
           cont ? "continue_seconds with source='model'" : "path='dynamics'");
    r.emplace(cont ? synth::synthesize_continuation(model, keys.front(), a.continue_seconds, o)
                   : synth::synthesize(model, keys, o));
  }
  if (cont) o.path = synth::PathKind::Spline;  // as synthesize_continuation draws it
  r->clip.name = a.name;
  py::object report = json_to_python(synth::synth_to_json(*r, o));
  return py::make_tuple(std::make_shared<motion::Clip>(std::move(r->clip)), report);
}

// A CMU MotionBuilder-friendly T-pose first frame is not motion (as the CLI's metrics).
motion::Clip without_tpose(const motion::Clip& c, bool keep_tpose) {
  motion::Clip out = c;
  if (!keep_tpose && c.frame_count() > 1 && motion::first_frame_is_tpose(c)) {
    motion::FrameMatrix rest = c.frames.bottomRows(c.frame_count() - 1);
    out.frames = rest;
  }
  return out;
}

}  // namespace

void bind_synth(py::module_& m) {
  m.def(
      "synth",
      [](const model::PoseModel& model, const std::vector<std::string>& keys, const std::string& source,
         const std::string& path, std::optional<int> frames_per_segment, std::optional<std::vector<double>> seconds,
         std::optional<double> duration, std::optional<double> fps, double blend, bool foot_lock, bool exact_timing,
         std::optional<double> min_height, bool smooth, std::optional<double> continue_seconds,
         const std::string& name, const std::string& base, int grid, int levels, bool keep_heading,
         const std::string& normalize, const std::string& parts, const std::string& threshold, bool nearest) {
        SynthArgs a;
        a.keys = keys;
        a.source = source;
        a.path = path;
        a.frames_per_segment = frames_per_segment;
        if (seconds) a.seconds = *seconds;
        a.duration = duration.value_or(0);
        a.fps = fps.value_or(0);
        a.blend = blend;
        a.foot_lock = foot_lock;
        a.exact_timing = exact_timing;
        if (min_height) a.min_height = *min_height;
        a.smooth = smooth;
        a.continue_seconds = continue_seconds.value_or(0);
        a.name = name;
        model.require_motion("motion synthesis");
        a.spec.base = base;
        a.spec.grid = grid;
        a.spec.levels = levels;
        a.spec.keep_heading = keep_heading;
        a.spec.normalization = maps::parse_normalization(normalize);
        maps::check_grid_fits(model, grid);
        a.spec.parts = maps::model_parts(model, parts);
        for (const auto& w : a.spec.parts->warnings) warn(w);
        a.threshold = threshold;
        a.nearest = nearest;
        return run_synth(model, a);
      },
      py::arg("model"), py::arg("keys"), py::kw_only(), py::arg("source") = synth::source_name(synth::kDefaultSource),
      py::arg("path") = synth::path_kind_name(synth::kDefaultPath),
      py::arg("frames_per_segment") = py::none(), py::arg("seconds") = py::none(), py::arg("duration") = py::none(),
      py::arg("fps") = py::none(), py::arg("blend") = synth::kDefaultBlendSeconds, py::arg("foot_lock") = true,
      py::arg("exact_timing") = false, py::arg("min_height") = py::none(), py::arg("smooth") = false,
      py::arg("continue_seconds") = py::none(), py::arg("name") = "synth",
      py::arg("base") = std::string(maps::kDefaultBase), py::arg("grid") = maps::kDefaultGrid,
      py::arg("levels") = maps::kDefaultLevels, py::arg("keep_heading") = false,
      py::arg("normalize") = std::string(maps::kDefaultNormalization), py::arg("parts") = "",
      py::arg("threshold") = std::string(maps::kDefaultThreshold), py::arg("nearest") = true,
      R"(Synthesise a motion through key points, as `posemap synth`.

keys: 'x:X,Y', 'frame:CLIP:INDEX', 'query:LABELS[@RANK]' or 'pose:FILE.bvh:FRAME', in order
  (one key with continue_seconds).  source: 'captured' or 'model'; path: 'spline',
  'linear', 'confident' or 'dynamics'; one timing of frames_per_segment, seconds (one
  value or one per segment) and duration (none: the training clips' tempo); fps,
  blend, foot_lock, exact_timing, min_height, smooth as the CLI's options; base, grid,
  levels, keep_heading, normalize, parts, threshold and nearest for query keys.
Returns (clip, report): the motion as a Clip named `name`, and the report of
`posemap synth --json` as a dict (without its 'output' and 'picture').)");
  m.def(
      "metrics",
      [](const motion::Clip& clip, const std::vector<std::shared_ptr<motion::Clip>>& references,
         std::optional<double> floor, bool keep_tpose) {
        const motion::Clip c = without_tpose(clip, keep_tpose);
        std::vector<motion::Clip> refs;
        for (const auto& r : references) refs.push_back(without_tpose(*r, keep_tpose));
        motion::MetricsOptions o;
        o.floor = floor;
        nlohmann::json j;
        {
          py::gil_scoped_release release;
          j = motion::metrics_to_json(motion::compare_motion(c, refs, o));
        }
        return json_to_python(j);
      },
      py::arg("clip"), py::arg("references") = std::vector<std::shared_ptr<motion::Clip>>{}, py::kw_only(),
      py::arg("floor") = py::none(), py::arg("keep_tpose") = false,
      R"(Motion-quality figures of a clip, as `posemap metrics --json` (without its 'clip' and 'references'):
joint speed, pops, root turn, foot contacts and slide, penetration, levitation, knees,
root travel, bone drift and jerk, beside the reference clips' own at the clip's frame
time.  A T-pose first frame is dropped unless keep_tpose.)");
}

}  // namespace posemap::python
