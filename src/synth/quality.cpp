#include "synth/quality.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "base/error.h"
#include "gp/train_estimate.h"
#include "maps/filmstrip.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "motion/bvh.h"
#include "model/train_plan.h"
#include "motion/clip_folder.h"
#include "motion/retarget.h"
#include "motion/samples.h"
#include "synth/key_poses.h"
#include "synth/references.h"

namespace posemap::synth {

TrainedRig train_rig(const RigSpec& spec, int iterations) {
  std::vector<motion::Clip> clips;
  if (spec.files.empty()) clips = motion::sample_clips();
  for (const auto& f : spec.files) clips.push_back(motion::read_bvh(f));
  motion::DatasetOptions dopt;
  dopt.every = spec.every;
  dopt.selections = spec.selections;
  motion::Dataset data = motion::build_dataset(clips, dopt);
  gp::SgplvmOptions so;
  so.warn = [](const std::string&) {};
  gp::TrainOptions to;
  to.optimizer_options.max_iterations = iterations;
  to.back_constraints = true;
  model::PoseModel model = model::train_pose_model(data, motion::EncodingKind::Continuous, so, to).model;
  // The references: each clip's frames the dataset took, at the clip's rate.
  std::vector<motion::Clip> refs;
  for (size_t i = 0; i < clips.size(); ++i) {
    const motion::Segment& seg = data.segments[i];
    motion::Clip c = clips[i];
    int first = seg.source_first_frame, last = first + (seg.rows - 1) * seg.step;
    motion::FrameMatrix rows = c.frames.middleRows(first, last - first + 1);
    c.frames = rows;
    refs.push_back(std::move(c));
  }
  return {spec, std::move(model), std::move(refs)};
}

TrainedRig rig_from_model(RigSpec spec, model::PoseModel model) {
  std::vector<motion::Clip> refs = captured_references(model);
  return {std::move(spec), std::move(model), std::move(refs)};
}

std::vector<motion::Clip> read_clip_folder(const std::filesystem::path& folder, std::vector<std::string>* skipped) {
  return motion::read_training_clips({folder}, [skipped](const std::filesystem::path& p, const std::string& why) {
    if (skipped) skipped->push_back(fmt::format("{}: {}", p.string(), why));
  });
}

model::PoseModel train_like_cli(const std::vector<motion::Clip>& clips, int iterations) {
  const motion::Dataset data = motion::build_dataset(clips, {});
  gp::SgplvmOptions so;
  so.warn = [](const std::string&) {};
  gp::TrainOptions to;
  to.optimizer_options.max_iterations = iterations;
  to.back_constraints = model::kDefaultBackConstraints;
  // The CLI's plan and defaults (model/train_plan.h).
  model::TrainRequest req;
  req.rows = data.rows();
  req.features = data.skeleton.channel_count;
  req.iterations = iterations;
  const gp::ModelChoice choice = model::plan_training(req, 0).choice;
  model::TrainedPoseModel t = model::train_pose_model(data, model::kDefaultEncoding, so, to, choice);
  t.model.set_training_info({{"optimizer", gp::optimizer_name(t.report.optimizer)},
                             {"model", gp::model_kind_name(t.model.gp().kind())},
                             {"iterations", t.report.iterations},
                             {"seconds", t.report.seconds},
                             {"stop_reason", gp::stop_reason_name(t.report.reason)},
                             {"objective", t.report.objective}});
  return std::move(t.model);
}

namespace {

// Each clip's floor: the 5th percentile of its frames' lowest foot point.
double clip_floor(const motion::Clip& c, const motion::Figure& figure) {
  const motion::Track t = motion::make_track(c, figure.root);
  std::vector<double> low;
  for (const auto& p : t.position) low.push_back(motion::lowest_foot_point(p, figure));
  std::nth_element(low.begin(), low.begin() + static_cast<long>(low.size() / 20), low.end());
  return low[low.size() / 20];
}

}  // namespace

// As synth/captured_library.h's Library builds and levels its clips.
std::vector<motion::Clip> captured_references(const model::PoseModel& model) {
  std::vector<motion::Clip> clips = captured_clips(model);
  motion::Dataset cap;
  cap.skeleton = model.skeleton();
  cap.frame_time = model.frame_time();
  cap.segments = model.segments();
  cap.frames.resize(model.latent().rows(), model.skeleton().channel_count);
  for (std::size_t s = 0; s < clips.size(); ++s)
    cap.frames.middleRows(cap.segments[s].first_row, cap.segments[s].rows) = clips[s].frames;
  std::vector<const motion::Clip*> ptr;
  for (const auto& c : clips) ptr.push_back(&c);
  const motion::Figure figure = motion::analyse_figure(ptr);
  if (figure.legs.empty()) return clips;
  const motion::Encoding enc = motion::Encoding::fit(motion::EncodingKind::Continuous, cap);
  Eigen::MatrixXd C = enc.encode(cap);
  const std::vector<std::string> names = enc.feature_names();
  const auto it = std::find(names.begin(), names.end(), "root.height");
  if (it == names.end()) return clips;
  std::vector<double> floors;
  for (const motion::Clip& c : clips) floors.push_back(clip_floor(c, figure));
  std::vector<double> sorted = floors;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
  const double floor = sorted[sorted.size() / 2];
  const Eigen::Index h = it - names.begin();
  for (size_t s = 0; s < clips.size(); ++s) {
    const motion::Segment& g = cap.segments[s];
    C.col(h).segment(g.first_row, g.rows).array() += floor - floors[s];
    clips[s].frames = enc.decode(C.middleRows(g.first_row, g.rows));
  }
  return clips;
}

namespace {

// Figure::root's horizontal path over frames [a, b] of a clip (file units).
double root_travel(const motion::Clip& c, int a, int b, const motion::Figure& figure) {
  const motion::Track t = motion::make_track(c, figure.root);
  double d = 0;
  for (int f = a; f < b; ++f) {
    Eigen::Vector3d step = t.position[static_cast<size_t>(f + 1)][static_cast<size_t>(figure.root)] -
                           t.position[static_cast<size_t>(f)][static_cast<size_t>(figure.root)];
    step[figure.up_axis] = 0;
    d += step.norm();
  }
  return d;
}

struct FrameRef {
  int clip = -1, frame = -1;
};
// A frame key's clip (index into the references) and frame in it.
FrameRef frame_ref(const model::PoseModel& model, const KeySpec& spec) {
  const int row = maps::training_row(model, spec.clip, spec.index);
  const auto& segs = model.segments();
  for (size_t s = 0; s < segs.size(); ++s)
    if (row >= segs[s].first_row && row < segs[s].first_row + segs[s].rows)
      return {static_cast<int>(s), row - segs[s].first_row};
  return {};
}

// The largest joint error at a model-source key the foot lock left alone,
// against the pose it is reached at (model_key_pose), and the largest change the lock made at a key (cm).
void model_key_errors(const TrainedRig& rig, QualityRun& run) {
  const double cm = run.metrics.figure.cm_per_unit;
  const motion::Skeleton& s = rig.model.skeleton();
  for (size_t k = 0; k < run.result.keys.size(); ++k) {
    if (k < run.result.key_change.size() && run.result.key_change[k] > 0) {
      run.key_lock_cm = std::max(run.key_lock_cm, run.result.key_change[k] * cm);
      continue;
    }
    // The body's pose as motion::key_pose_error measures it (the joints
    // under the figure's root, pelvis at the origin, heading removed): a
    // ground-level node above the pelvis (bandai's joint_Root) carries root
    // motion, not pose.
    motion::Clip want;
    want.skeleton = s;
    want.frame_time = run.result.clip.frame_time;
    want.frames = model_key_pose(rig.model, run.result.keys[k]);
    run.key_error_cm = std::max(
        run.key_error_cm, motion::key_pose_error(run.result.clip, run.result.key_frames[k], want, 0, run.metrics.figure) * cm);
  }
}

// Frame keys against their captured frames; travel and time of a run from
// one frame of a clip to a later one.
void captured_comparisons(const TrainedRig& rig, QualityRun& run) {
  const double cm = run.metrics.figure.cm_per_unit;
  std::vector<FrameRef> refs;
  for (size_t k = 0; k < run.result.keys.size(); ++k) {
    const KeySpec& spec = run.result.keys[k].spec;
    if (spec.kind == KeySpec::Kind::Query) {
      ++run.query_keys;
      const auto& answer = run.result.keys[k].answer;
      if (answer && answer->empty()) ++run.query_nearest;
    }
    if (spec.kind != KeySpec::Kind::Frame) {
      refs.push_back({});
      continue;
    }
    FrameRef f = frame_ref(rig.model, spec);
    if (f.clip >= static_cast<int>(rig.references.size())) f = {};
    if (f.clip >= 0) {
      // train_rig's references are at the clips' own rate, the rows every so many frames.
      const motion::Clip& c = rig.references[static_cast<size_t>(f.clip)];
      f.frame =
          std::min(static_cast<int>(std::lround(f.frame * rig.model.frame_time() / c.frame_time)), c.frame_count() - 1);
      try {
        const double e =
            motion::key_pose_error(run.result.clip, run.result.key_frames[k], c, f.frame, run.metrics.figure);
        run.frame_key_cm = std::max(run.frame_key_cm, e * cm);
        if (run.result.source == Source::Model) {
          motion::Clip gp = c;
          gp.frames = rig.model.pose_channels(run.result.keys[k].x.transpose());
          const double g = motion::key_pose_error(gp, 0, c, f.frame, run.metrics.figure);
          run.frame_key_gp_cm = std::max(run.frame_key_gp_cm, g * cm);
        }
      } catch (const Error&) {
        // train_rig's references are the clips as read: another subject's is not on the model's skeleton.
      }
    }
    refs.push_back(f);
  }
  if (refs.size() != 2 || refs[0].clip < 0 || refs[0].clip != refs[1].clip || refs[1].frame <= refs[0].frame) return;
  const motion::Clip& c = rig.references[static_cast<size_t>(refs[0].clip)];
  run.captured_seconds = (refs[1].frame - refs[0].frame) * c.frame_time;
  run.captured_travel_cm = root_travel(c, refs[0].frame, refs[1].frame, run.metrics.figure) * cm;
  const double seconds = (run.result.clip.frame_count() - 1) * run.result.clip.frame_time;
  run.time_ratio = seconds / run.captured_seconds;
  run.travel_ratio = run.metrics.clip.root_travel * cm / run.captured_travel_cm;
}

}  // namespace

QualityRun evaluate(const TrainedRig& rig, const std::vector<std::string>& keys, const SynthOptions& options,
                    const QueryContext& context) {
  std::vector<KeySpec> specs;
  for (const auto& k : keys) specs.push_back(parse_key_spec(k));
  QualityRun run;
  run.label = fmt::format("{} / {}", path_kind_name(options.path),
                          uses_data_tempo(options)           ? "data"
                          : !options.segment_seconds.empty() ? (options.exact_timing ? "seconds exact" : "seconds")
                                                             : (options.exact_timing ? "frames exact" : "frames"));
  run.result = synthesize(rig.model, resolve_keys(rig.model, specs, context), options);
  run.metrics = motion::compare_motion(run.result.clip, pick_clips(rig.references, clips_along(rig.model, run.result.path)));
  if (run.result.source == Source::Model) model_key_errors(rig, run);
  for (double e : run.result.key_error_cm) run.key_error_cm = std::max(run.key_error_cm, e);
  captured_comparisons(rig, run);
  return run;
}

QualityRun captured_between(const TrainedRig& rig, const std::string& from, const std::string& to) {
  const KeySpec a = parse_key_spec(from), b = parse_key_spec(to);
  if (a.kind != KeySpec::Kind::Frame || b.kind != KeySpec::Kind::Frame)
    fail("captured_between: two frame keys, not {} and {}", from, to);
  const FrameRef fa = frame_ref(rig.model, a), fb = frame_ref(rig.model, b);
  if (fa.clip < 0 || fa.clip != fb.clip || fb.frame <= fa.frame || fa.clip >= static_cast<int>(rig.references.size()))
    fail("captured_between: {} and {} are not two frames of one clip in order", from, to);
  const motion::Clip& c = rig.references[static_cast<size_t>(fa.clip)];
  QualityRun run;
  run.label = "capture";
  run.result.source = Source::Captured;
  run.result.clip = c;
  run.result.clip.frames = c.frames.middleRows(fa.frame, fb.frame - fa.frame + 1);
  run.result.key_frames = {0, fb.frame - fa.frame};
  run.metrics = motion::compare_motion(run.result.clip, {c});
  return run;
}

SlideBreakdown slide_breakdown(const QualityRun& run, double blend_seconds) {
  SlideBreakdown out;
  const motion::Clip& c = run.result.clip;
  const motion::Figure& fig = run.metrics.figure;
  const int n = c.frame_count(), up = fig.up_axis;
  if (n < 2 || fig.legs.empty()) return out;
  const double cm = fig.cm_per_unit, dt = c.frame_time;
  // Where each step is: 0 after a jump, 1 in GP poses, 2 elsewhere.
  std::vector<int> where(static_cast<size_t>(n), 2);
  for (const Transition& t : run.result.transitions)
    for (int f = t.frame; f < std::min(n, t.frame + static_cast<int>(std::ceil(blend_seconds / dt))); ++f)
      where[static_cast<size_t>(std::max(f, 0))] = 0;
  for (auto [a, b] : run.result.model_spans)
    for (int f = std::max(a, 0); f <= std::min(b, n - 1); ++f) where[static_cast<size_t>(f)] = 1;
  const motion::Track t = motion::make_track(c, fig.root);
  auto at = [&](int f, int j) -> const Eigen::Vector3d& {
    return t.position[static_cast<size_t>(f)][static_cast<size_t>(j)];
  };
  int count[3] = {0, 0, 0};
  double sum[3] = {0, 0, 0};
  for (const motion::LegChain& leg : fig.legs) {
    auto lowest = [&](int f) {
      int j0 = leg.foot.front();
      for (int j : leg.foot)
        if (at(f, j)[up] < at(f, j0)[up]) j0 = j;
      return j0;
    };
    auto down = [&](int f) { return (at(f, lowest(f))[up] - run.metrics.floor) * cm < 3.0; };
    for (int f = 0; f + 1 < n; ++f) {
      if (!down(f) || !down(f + 1)) continue;
      const int j = lowest(f);
      Eigen::Vector3d step = at(f + 1, j) - at(f, j);
      step[up] = 0;
      const int w = where[static_cast<size_t>(f)];
      ++count[w];
      sum[w] += step.norm() * cm / dt;
    }
  }
  auto mean = [&](int w) { return count[w] ? sum[w] / count[w] : 0.0; };
  out = {count[0], count[1], count[2], mean(0), mean(1), mean(2)};
  return out;
}

std::vector<std::string> missed_targets(const QualityRun& run) {
  if (!run.metrics.reference) return {"no reference clips"};
  std::vector<std::string> out;
  const motion::MotionMetrics& m = run.metrics.clip;
  const motion::MotionMetrics& r = *run.metrics.reference;
  const double cm = run.metrics.figure.cm_per_unit;
  auto check = [&](bool ok, const std::string& what) {
    if (!ok) out.push_back(what);
  };
  auto ratio = [](double a, double b) {
    return b > 0 ? a / b : (a > 0 ? std::numeric_limits<double>::infinity() : 1.0);
  };
  check(m.fastest_speed_p99 <= 1.2 * r.fastest_speed_p99, fmt::format("fastest joint p99 {:.2f}x the captures' (> 1.2)",
                                                                      ratio(m.fastest_speed_p99, r.fastest_speed_p99)));
  check(m.fastest_speed_max <= 1.5 * r.fastest_speed_max, fmt::format("fastest joint max {:.2f}x the captures' (> 1.5)",
                                                                      ratio(m.fastest_speed_max, r.fastest_speed_max)));
  check(m.pop_share <= 0.005, fmt::format("pops in {:.2f} % of the steps (> 0.5 %)", 100 * m.pop_share));
  check(m.straight_knee_share <= r.straight_knee_share + 0.02,
        fmt::format("straight knees {:.1f} % (> the captures' {:.1f} % + 2)", 100 * m.straight_knee_share,
                    100 * r.straight_knee_share));
  check(m.levitation_max <= r.levitation_max + 1e-9,
        fmt::format("both feet up {:.2f} s (> the captures' longest {:.2f} s)", m.levitation_max, r.levitation_max));
  // A mean slide under 1 cm/s cannot be seen: the references' own is taken as
  // at least that (a run, never slow near the floor, has none under the
  // height+speed rule, and any slow foot of the output would be "inf x").
  const double least = 1.0 / cm;
  check(m.slide_height_mean <= 1.5 * std::max(r.slide_height_mean, least),
        fmt::format("foot slide (height rule) {:.2f}x (> 1.5)", ratio(m.slide_height_mean, r.slide_height_mean)));
  check(m.slide_height_speed_mean <= 1.5 * std::max(r.slide_height_speed_mean, least),
        fmt::format("foot slide (height+speed rule) {:.2f}x (> 1.5)",
                    ratio(m.slide_height_speed_mean, r.slide_height_speed_mean)));
  check(m.penetration_max * cm <= 1.0, fmt::format("a foot {:.1f} cm below the floor (> 1)", m.penetration_max * cm));
  if (run.frame_key_cm >= 0)
    check(run.frame_key_cm <= 1.0,
          fmt::format("a frame key {:.2f} cm from its captured frame (> 1)", run.frame_key_cm));
  if (run.result.source == Source::Captured && !std::isnan(run.travel_ratio)) {
    check(run.travel_ratio >= 0.8 && run.travel_ratio <= 1.25,
          fmt::format("travel {:.2f}x the captured (not 0.8-1.25)", run.travel_ratio));
    check(run.time_ratio >= 0.8 && run.time_ratio <= 1.25,
          fmt::format("time {:.2f}x the captured (not 0.8-1.25)", run.time_ratio));
  }
  return out;
}

namespace {

// Frames to draw: the keys and `count` frames in all, evenly spread.
std::vector<int> picked_frames(int frames, const std::vector<int>& keys, int count) {
  std::vector<int> picked(keys.begin(), keys.end());
  const int extra = std::max(0, count - static_cast<int>(picked.size()));
  for (int i = 0; i < extra; ++i) {
    const int f = static_cast<int>(std::lround((i + 0.5) * (frames - 1) / extra));
    picked.push_back(f);
  }
  std::sort(picked.begin(), picked.end());
  picked.erase(std::unique(picked.begin(), picked.end()), picked.end());
  return picked;
}

std::string frame_label(const QualityRun& run, int f) {
  const SynthResult& r = run.result;
  std::string s = fmt::format("{:.2f}s", f * r.clip.frame_time);
  for (size_t k = 0; k < r.key_frames.size(); ++k)
    if (r.key_frames[k] == f) s += fmt::format(" key{}", k + 1);
  for (auto [a, b] : r.model_spans)
    if (f >= a && f <= b) s += " GP";
  return s;
}

}  // namespace

Image run_filmstrip(const TrainedRig& rig, const QualityRun& run, const std::string& title, int poses) {
  const motion::Clip& c = run.result.clip;
  const int n = c.frame_count();
  if (n == 0) fail("run_filmstrip: the run has no frames");
  const motion::Figure& fig = run.metrics.figure;
  const double cm = fig.cm_per_unit;
  const motion::Track track = motion::make_track(c, fig.root);
  const auto contact = motion::detect_contacts(track, fig, run.metrics.floor);
  const maps::Parts parts = maps::model_parts(rig.model);
  // Each pose turned to one heading (the continuous encoding's single pose:
  // root over the origin, heading 0, its height kept), so that one side view
  // shows every pose from the side however the motion turns.
  motion::Dataset d;
  d.skeleton = c.skeleton;
  d.frame_time = c.frame_time;
  d.frames = c.frames;
  d.segments = {motion::Segment{"run", 0, n, 0, 1}};
  const motion::Encoding enc = motion::Encoding::fit(motion::EncodingKind::Continuous, d);
  const Eigen::MatrixXd features = enc.encode(d);
  auto strip = [&](const std::vector<int>& frames, std::vector<std::string> labels, const std::string& head) {
    maps::FilmstripOptions o;
    o.columns = static_cast<int>(frames.size());
    o.cell = 170;
    o.title = head;
    o.labels = std::move(labels);
    o.floor = run.metrics.floor;
    o.contact.assign(contact.size(), {});
    motion::FrameMatrix rows(static_cast<Eigen::Index>(frames.size()), c.skeleton.channel_count);
    for (size_t i = 0; i < frames.size(); ++i) {
      rows.row(static_cast<Eigen::Index>(i)) = enc.decode_pose(features.row(frames[i]));
      for (size_t l = 0; l < contact.size(); ++l) o.contact[l].push_back(contact[l][static_cast<size_t>(frames[i])]);
    }
    return maps::render_poses(c.skeleton, rows, parts, fig, o);
  };
  const std::vector<int> even = picked_frames(n, run.result.key_frames, poses);
  std::vector<std::string> labels;
  for (int f : even) labels.push_back(frame_label(run, f));
  Image top = strip(even, labels, title);
  // The fastest step, with the frames around it.
  const std::vector<double> speeds = motion::fastest_joint_speeds(track);
  if (speeds.empty()) return top;
  const int s = static_cast<int>(std::max_element(speeds.begin(), speeds.end()) - speeds.begin());
  const int first = std::clamp(s - 3, 0, std::max(0, n - 8)), last = std::min(n - 1, first + 7);
  std::vector<int> around;
  std::vector<std::string> around_labels;
  for (int f = first; f <= last; ++f) {
    around.push_back(f);
    around_labels.push_back(fmt::format("{}{}", f, f == s ? " >" : f == s + 1 ? " <" : ""));
  }
  const double threshold = run.metrics.clip.pop_threshold;
  Image bottom = strip(around, around_labels,
                       fmt::format("fastest step: frames {} > {}, {:.0f} cm/s ({}the pop threshold {:.0f})", s, s + 1,
                                   speeds[static_cast<size_t>(s)] * cm,
                                   speeds[static_cast<size_t>(s)] > threshold ? "over " : "under ", threshold * cm));
  Image out(std::max(top.width(), bottom.width()), top.height() + bottom.height(), Rgb{255, 255, 255});
  out.paste(top, 0, 0);
  out.paste(bottom, 0, top.height());
  return out;
}

}  // namespace posemap::synth
