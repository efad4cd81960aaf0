// What a synthesised motion is measured against (docs/maps-and-synthesis.md
// "Motion quality metrics"): the training clips it passes through, not every
// clip of the folder.  A walk made of walk frames is compared with the walk,
// not with the walk, the dance and the climb pooled, whose knee angles and
// flights say nothing about it.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "model/pose_model.h"
#include "motion/bvh.h"

namespace posemap::synth {

// Each point of `path` (one row per output frame) votes for the clip of its
// nearest training row in latent space; the clips with at least
// `min_share` of the votes (and always the one with most), in clip order.
// By default every clip with a vote: a jump played for 5 % of a motion is
// part of what it is made of, and without it its speeds would count as pops.
std::vector<int> clips_along(const model::PoseModel& model, const Eigen::MatrixXd& path, double min_share = 0.0);

// clips[i] for each i in `which`.
std::vector<motion::Clip> pick_clips(const std::vector<motion::Clip>& clips, const std::vector<int>& which);

}  // namespace posemap::synth
