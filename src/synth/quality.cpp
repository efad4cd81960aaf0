#include "synth/quality.h"

#include <fmt/format.h>

#include <algorithm>

#include "base/error.h"
#include "maps/pose_maps.h"
#include "motion/bvh.h"
#include "motion/samples.h"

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

QualityRun evaluate(const TrainedRig& rig, const std::vector<std::string>& keys, const SynthOptions& options,
                    const QueryContext& context) {
  std::vector<KeySpec> specs;
  for (const auto& k : keys) specs.push_back(parse_key_spec(k));
  QualityRun run;
  run.label = fmt::format("{} / {}", path_kind_name(options.path),
                          options.tempo_data                 ? "data"
                          : !options.segment_seconds.empty() ? (options.exact_timing ? "seconds exact" : "seconds")
                                                             : (options.exact_timing ? "frames exact" : "frames"));
  run.result = synthesize(rig.model, resolve_keys(rig.model, specs, context), options);
  run.metrics = motion::compare_motion(run.result.clip, rig.references);
  const double cm = run.metrics.figure.cm_per_unit;
  const motion::Skeleton& s = rig.model.skeleton();
  for (size_t k = 0; k < run.result.keys.size(); ++k) {
    if (run.result.key_change[k] > 0) {
      run.key_lock_cm = std::max(run.key_lock_cm, run.result.key_change[k] * cm);
      continue;
    }
    Eigen::MatrixXd x = run.result.keys[k].x.transpose();
    Eigen::RowVectorXd want = rig.model.pose_channels(x).row(0);
    Eigen::MatrixX3d a = motion::normalized_positions(s, want.data(), false);
    Eigen::MatrixX3d b = motion::normalized_positions(s, run.result.clip.frames.row(run.result.key_frames[k]).data(), false);
    run.key_error_cm = std::max(run.key_error_cm, (a - b).rowwise().norm().maxCoeff() * cm);
  }
  return run;
}

std::vector<std::string> missed_targets(const QualityRun& run) {
  std::vector<std::string> out;
  const motion::MotionMetrics& m = run.metrics.clip;
  if (!run.metrics.reference) return {"no reference clips"};
  const motion::MotionMetrics& r = *run.metrics.reference;
  const double cm = run.metrics.figure.cm_per_unit;
  auto check = [&](bool ok, const std::string& what) {
    if (!ok) out.push_back(what);
  };
  check(m.joint_speed_p99 <= 1.2 * r.joint_speed_p99,
        fmt::format("joint speed p99 {:.0f} cm/s > 1.2 x training's {:.0f}", m.joint_speed_p99 * cm, r.joint_speed_p99 * cm));
  check(m.joint_speed_max <= 1.5 * r.joint_speed_max,
        fmt::format("joint speed max {:.0f} cm/s > 1.5 x training's {:.0f}", m.joint_speed_max * cm, r.joint_speed_max * cm));
  check(m.root_turn_max <= r.root_turn_max,
        fmt::format("root turn per frame max {:.2f} deg > training's {:.2f}", m.root_turn_max, r.root_turn_max));
  check(m.slide_mean <= 1.5 * r.slide_mean,
        fmt::format("foot slide mean {:.1f} cm/s > 1.5 x training's {:.1f}", m.slide_mean * cm, r.slide_mean * cm));
  check(m.penetration_max * cm <= 1.0, fmt::format("a foot {:.2f} cm below the floor", m.penetration_max * cm));
  check(run.key_error_cm <= 1.0, fmt::format("a key pose missed by {:.2f} cm", run.key_error_cm));
  return out;
}

}  // namespace posemap::synth
