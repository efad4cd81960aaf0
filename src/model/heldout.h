// Held-out evaluation of the inverse mapping (docs/inverse-mapping.md):
// train on the first part of a clip, map every later frame to the
// latent space and back (f(x*(y))), and compare its joints with the frame's,
// beside two baselines in the same features: the nearest training frame
// (scaled by the model's w) and PCA to 2-D.  Errors are per joint and frame,
// world positions with the pelvis at the origin and the heading removed
// (normalized_positions), over the joints below the motion root, in cm.
#pragma once

#include <string>

#include "gp/projection.h"
#include "gp/train_estimate.h"
#include "motion/encoding.h"
#include "motion/skeleton.h"

namespace posemap::model {

struct HeldOutOptions {
  motion::EncodingKind encoding = motion::EncodingKind::Continuous;
  double train_fraction = 0.7;  // the first 70% of the frames train, the rest test
  int every = 1;                // keep every K-th frame of both parts
  int train_every = 0;          // of the training part instead (0: every), as a
                                // full-rate sparse model against a subsampled dense one
  gp::ModelChoice model;        // dense (default) or sparse, with its M
  int iterations = 1000;        // optimiser iterations (posemap train's default; SCG dense, L-BFGS sparse)
  bool back_constraints = false;  // train with them (gp/back_constraint.h)
  double cm_per_unit = 1.0;     // the clip's length unit in cm
  gp::ProjectOptions project;   // sequential and threads are set by the evaluation
  bool joint_guard = true;      // model::project_poses's guard (eq. I4)
};

struct ErrorSummary {
  double mean = 0.0;  // cm
  double p95 = 0.0;   // cm
};

struct HeldOutResult {
  int train_rows = 0;
  int test_rows = 0;
  ErrorSummary posemap;  // f(x*(y)) on the held-out frames
  ErrorSummary nearest;  // the nearest training frame
  ErrorSummary pca2;     // PCA to 2-D and back
  ErrorSummary fit;      // training frames at their own latent points, f(x_i)
  double noise_floor = 0.0;  // σ₀² of the model (dense models)
  double train_seconds = 0.0;
};

HeldOutResult held_out_evaluation(const motion::Clip& clip, const HeldOutOptions& options);

// The length unit of the clips of ../shared/mocap by rig folder (cm per
// file unit: CMU 0.056444 m, Bandai cm, ...); 1 for an unknown folder.
double shared_rig_cm_per_unit(const std::string& rig_folder);

}  // namespace posemap::model
