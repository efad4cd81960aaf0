// Continuing a motion from a key by the model's GPDM dynamics (method.md
// §3.1 and §6.6): the dynamics' mean prediction (M10), iterated once per
// training row time from the key, gives the latent path; synthesis then
// decodes it like any other (a C² curve through the predicted points,
// retimed to the training clips' pace, foot lock, metrics).
#pragma once

#include <Eigen/Core>

#include <vector>

#include "model/pose_model.h"
#include "synth/synth.h"

namespace posemap::synth {

// The points leading to the key, oldest first, as many as the dynamics'
// order: for a training frame, the frames before it in its clip; else the
// key with the step of the nearest training point before it (so a second
// order continuation starts at the training clips' speed there).
Eigen::MatrixXd continuation_history(const model::PoseModel& model, const ResolvedKey& key);

// The `steps` latent points after the key (not including it), each the
// mean prediction from the ones before, or fewer: the prediction ends where
// it would leave the training points' box widened by a tenth (beyond it the
// mean is the kernel's linear term, which can grow without bound).  Throws
// Error naming --continue when the model has no dynamics, or when the very
// first step leaves.
Eigen::MatrixXd continue_latent(const model::PoseModel& model, const ResolvedKey& key, int steps);

// The key followed by every `stride`-th predicted point and the last one
// ("dynamics step i").
std::vector<ResolvedKey> continuation_keys(const model::PoseModel& model, const ResolvedKey& key, int steps,
                                           int stride = 1);

// The motion continued from `key` for about `seconds` (within a quarter
// second where the dynamics keep moving): a C² curve through the predicted points, timed by the retiming of
// method.md §6.4 (the training clips' pace, held within their joint speed
// and turn rate) rather than one row time per step, which the GP mean's
// steps overrun where they are longer than the training clips'.  The number
// of steps is found in up to eight passes (scaled by the time each took, then
// bisected); where the dynamics settle the motion can stay shorter than
// asked (the closest is returned).  `base`'s path and timing options are
// replaced.
SynthResult synthesize_continuation(const model::PoseModel& model, const ResolvedKey& key, double seconds,
                                    SynthOptions base = {});

}  // namespace posemap::synth
