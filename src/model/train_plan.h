// What a training run will be, decided in one place for `posemap train`, the
// studio and the demo (docs/architecture.md, "The training plan"): the
// product's training defaults; which GP, dense or sparse, and why; what it
// will cost in memory and time; and the runs refused before anything large
// is allocated.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "gp/train_estimate.h"
#include "motion/encoding.h"

namespace posemap::model {

// The training defaults, defined once: `posemap train`'s options, POST
// /api/train, the studio page (GET /api/defaults), the demo and the Python
// module read these.
inline constexpr int kDefaultIterations = 1000;
inline constexpr motion::EncodingKind kDefaultEncoding = motion::EncodingKind::Continuous;
inline constexpr int kDefaultLatentDim = 2;
// Back-constraints (gp/back_constraint.h) keep each clip's trajectory in one
// piece: without them real full-rate clips tear into distant pieces (a
// 120 Hz SFU jump gave a latent space no path could use), and the paper's
// two queries on the samples answer only with them (the demo).
inline constexpr bool kDefaultBackConstraints = true;
// The default for a run: on for motion clips; a plain matrix (`--matrix`)
// and the plain GPLVM (`--plain`, as GPy and GPc train it) keep the model
// their peers train, without them.
inline bool default_back_constraints(bool motion_clips, bool plain) {
  return kDefaultBackConstraints && motion_clips && !plain;
}

// What a run asks for.
struct TrainRequest {
  long long rows = 0;
  int features = 0;
  int latent_dim = kDefaultLatentDim;
  int iterations = kDefaultIterations;
  int threads = 0;
  gp::ModelChoice choice{gp::ModelKind::Auto, gp::kDefaultInducing};
  bool dynamics = false;  // GPDM terms: the dense model only
  bool back_constraints = kDefaultBackConstraints;
  // Continuing a model of this kind (choice.inducing: its own M).
  std::optional<gp::ModelKind> resumed;
  long long dense_max_rows = 0;  // > 0: no dense model on more rows (the studio's ceiling)
  double max_hours = 0;          // > 0: a run estimated to take longer is refused (TooLong)
  gp::FitAdvice advice;          // what a memory refusal may advise
};

// A run that cannot be, with the reason in the library's words; the CLI and
// the server say it with their own option names.
enum class Refusal {
  None,
  SparseDynamics,  // dynamics asked of the sparse model (asked for, or resumed)
  DenseCeiling,    // dynamics need the dense model, above dense_max_rows
  TooLong,         // estimated over max_hours (the plan's estimate and fits say by how much, and what would fit)
};

// What would bring a run over max_hours within it (Refusal::TooLong).
struct TimeFit {
  int iterations = 0;  // at most this many iterations (0: not even one)
  int every = 0;       // keeping every K-th row (0: not offered, or none fits)
  std::optional<gp::TrainEstimate> sparse;  // the sparse model instead of the dense one, when it fits
};

struct TrainPlan {
  gp::ModelChoice choice;  // kind resolved: Dense or Sparse
  std::string reason;      // why that kind, a clause: "more than 1000 rows", "as asked", ...
  gp::TrainEstimate estimate;
  Refusal refusal = Refusal::None;
  TimeFit fits;  // for TooLong
};

// Decides the GP and its estimate.  A refusal of kind (Refusal) is returned,
// not thrown, so the caller can name its own options; a run that would not
// fit in `available_memory` bytes (0: unknown) throws Error naming the
// figure (gp::check_fits).  The memory check comes first: a run that fits
// in neither is refused for its memory.
TrainPlan plan_training(const TrainRequest& request, std::uint64_t available_memory);

}  // namespace posemap::model
