// Motion quality on trained rigs, shared by bench/bench_quality.cpp and the
// synthesis tests: train a model on clips, synthesise through keys, and
// measure the result against the captured training clips at the output frame
// time (motion/metrics.h).
//
// The quality targets of docs/quality.md (missed_targets), on a run against the captured clips
// the model was trained on:
//   fastest-joint speed   p99 ≤ 1.2 × the captures', max ≤ 1.5 ×
//   pops                  ≤ 0.5 % of the steps
//   straight knees        share ≤ the captures' share + 2 points
//   levitation            ≤ the captures' longest flight
//   foot slide            mean ≤ 1.5 × the captures' under both contact rules
//                         (height; height + speed)
//   floor                 no foot more than 1 cm below it
//   frame keys            each output frame at a frame key within 1 cm of the
//                         captured frame (motion::key_pose_error)
//   travel and tempo      a segment between two frames of one clip, in order:
//                         0.8-1.25 × the captured root travel in 0.8-1.25 ×
//                         the captured time (captured source only; the model
//                         source reports them)
#pragma once

#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "base/image.h"
#include "model/pose_model.h"
#include "motion/dataset.h"
#include "motion/metrics.h"
#include "synth/synth.h"

namespace posemap::synth {

struct RigSpec {
  std::string name;
  std::vector<std::filesystem::path> files;                      // empty: the built-in samples
  std::vector<std::optional<motion::ClipSelection>> selections;  // per file (after a T-pose frame is dropped)
  int every = 1;
};

struct TrainedRig {
  RigSpec spec;
  model::PoseModel model;
  // What every run is measured against, whichever source made it.
  // rig_from_model: the captured clips the model was trained on (its
  // training rows, one clip per segment at the rows' frame time), each on the
  // one floor the captured source levels them to (captured_references).
  // train_rig: each clip's selected frames as read, at the clip's own rate.
  std::vector<motion::Clip> references;
};
// A small model for the tests: continuous encoding, back-constraints,
// `iterations` SCG iterations (dense GP).
TrainedRig train_rig(const RigSpec& spec, int iterations);
// A rig around a trained model; references = captured_references(model).
TrainedRig rig_from_model(RigSpec spec, model::PoseModel model);

// The clips of a folder as `posemap train FOLDER` reads them: every .bvh
// under it (recursively, in path order); a clip that cannot be read, or has
// another rig or frame rate than the first, is skipped (its reason appended
// to `skipped`).  Throws Error when none is left.
std::vector<motion::Clip> read_clip_folder(const std::filesystem::path& folder,
                                           std::vector<std::string>* skipped = nullptr);
// A model trained as `posemap train` trains with every default
// (model/train_plan.h): all frames, continuous encoding, q = 2, scaled, joint
// scales, back-constraints, no dynamics, 1000 iterations, the optimiser and
// GP by the training plan (above 1000 rows the sparse GP with 200 inducing
// inputs and L-BFGS, else the dense GP and SCG).
model::PoseModel train_like_cli(const std::vector<motion::Clip>& clips, int iterations = 1000);
// The model's training rows as captured (PoseModel::training_features,
// decoded), one clip per segment, each clip's root height shifted so that its
// floor (the 5th percentile of its frames' lowest foot point) is the clips'
// median floor: the clips the captured source plays (method.md §6.8), on the
// floor it plays them on.
std::vector<motion::Clip> captured_references(const model::PoseModel& model);

struct QualityRun {
  std::string label;  // "spline / data", ...
  SynthResult result;
  motion::MetricsReport metrics;  // against TrainedRig::references
  // Model source: the largest joint error at a key the foot lock left alone,
  // against f(key) (root-relative, heading removed); captured source: the
  // largest of SynthResult::key_error_cm.
  double key_error_cm = 0.0;
  double key_lock_cm = 0.0;  // largest change the foot lock made at a key
  // Frame keys against their captured frames (motion::key_pose_error, cm);
  // -1 when the keys hold no frame key.
  double frame_key_cm = -1.0;
  // Model source: f(x) at the frame keys against their captured frames (the
  // GP's own error there, before the foot lock; -1 when none).
  double frame_key_gp_cm = -1.0;
  // Query keys: how many, and how many had no answer at the levels asked
  // (their nearest match was used).
  int query_keys = 0, query_nearest = 0;
  // When the run has exactly two keys, frames a < b of one clip: the
  // captured root travel (cm) and time between them, and the output's over
  // the captured (else NaN).
  double captured_travel_cm = std::numeric_limits<double>::quiet_NaN();
  double captured_seconds = std::numeric_limits<double>::quiet_NaN();
  double travel_ratio = std::numeric_limits<double>::quiet_NaN();
  double time_ratio = std::numeric_limits<double>::quiet_NaN();
};
QualityRun evaluate(const TrainedRig& rig, const std::vector<std::string>& keys, const SynthOptions& options,
                    const QueryContext& context = {});

// The capture itself between two frame keys ("frame:CLIP:A", "frame:CLIP:B",
// A < B, one clip): its frames measured as a run is (result.clip, metrics;
// no keys, travel or time compared), the baseline of a run between them: a
// target the capture misses against the references pooled over every clip
// is missed by playing it back.  Throws Error for keys that are not that.
QualityRun captured_between(const TrainedRig& rig, const std::string& from, const std::string& to);

// Where a run's feet slide under the "height" contact rule (motion/metrics.h:
// a foot's lowest point under 3 cm above the run's floor at both ends of a
// step): the steps and their mean slide (cm/s) within `blend_seconds` after
// a jump of the captured source (SynthResult::transitions), in its spans of
// GP poses (model_spans), and elsewhere.
struct SlideBreakdown {
  int after_jump = 0, in_gp = 0, elsewhere = 0;
  double after_jump_cm_s = 0, in_gp_cm_s = 0, elsewhere_cm_s = 0;
};
SlideBreakdown slide_breakdown(const QualityRun& run, double blend_seconds);

// The quality targets (above); one line per target missed (empty: all met).
// Travel and tempo count for the captured source only.
std::vector<std::string> missed_targets(const QualityRun& run);

// A filmstrip of a run (maps/filmstrip.h, side view of each pose turned to
// one heading, feet in contact marked, the metrics' floor drawn): `poses`
// poses evenly over the motion,
// the keys among them, and below them the frames around its fastest step
// (the largest pop, if any), consecutive.
Image run_filmstrip(const TrainedRig& rig, const QualityRun& run, const std::string& title, int poses = 12);

}  // namespace posemap::synth
