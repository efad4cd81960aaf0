// Motion quality on trained rigs (issue 10's targets), shared by
// bench/bench_quality.cpp and the synthesis tests: train a model on clips,
// synthesise through keys with a path and timing, and measure the result
// against the training clips themselves at the output frame time.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "model/pose_model.h"
#include "motion/dataset.h"
#include "motion/metrics.h"
#include "synth/synth.h"

namespace posemap::synth {

struct RigSpec {
  std::string name;
  std::vector<std::filesystem::path> files;  // empty: the built-in samples
  std::vector<std::optional<motion::ClipSelection>> selections;  // per file (after a T-pose frame is dropped)
  int every = 1;
};

struct TrainedRig {
  RigSpec spec;
  model::PoseModel model;
  std::vector<motion::Clip> references;  // the training clips (selected frames) at their own frame time
};
// Continuous encoding, back-constraints, `iterations` SCG iterations.
TrainedRig train_rig(const RigSpec& spec, int iterations);

struct QualityRun {
  std::string label;                  // "spline / data", ...
  SynthResult result;
  motion::MetricsReport metrics;      // against TrainedRig::references
  double key_error_cm = 0.0;          // largest joint error at a key the foot lock left alone (root-relative, heading removed)
  double key_lock_cm = 0.0;           // largest change the foot lock made at a key
};
QualityRun evaluate(const TrainedRig& rig, const std::vector<std::string>& keys, const SynthOptions& options,
                    const QueryContext& context = {});

// The targets; one line per target missed (empty: all met).
std::vector<std::string> missed_targets(const QualityRun& run);

}  // namespace posemap::synth
