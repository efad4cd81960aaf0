// The model source's frame keys keep their captured pose (method.md §6.5
// "Keys keep their pose"): f(x) at a frame key's latent point is the GP's
// reconstruction of that frame, a few cm off on a sparse model; the captured
// frame's pose is blended in and out around the key instead.
#pragma once

#include <Eigen/Core>

#include <vector>

#include "model/pose_model.h"
#include "synth/synth.h"

namespace posemap::synth {

// F: the encoded features of the output frames (one row per frame);
// key_frames[k]: the output frame of keys[k].  For each frame key, the
// difference between its training row and F's row is added over ±`seconds`
// (fewer where a neighbouring key is nearer), weighted by the quintic
// smoothstep, so the key frame is the captured pose.  Velocity columns (the
// root's travel and turn) are left as they are.
void blend_in_frame_keys(const model::PoseModel& model, const std::vector<ResolvedKey>& keys,
                         const std::vector<int>& key_frames, const std::vector<Eigen::Index>& velocity_cols,
                         double frame_time, double seconds, Eigen::MatrixXd& F);

// The pose a model-source key is reached at (channels): a frame key's
// captured frame, any other key's f(x).
Eigen::RowVectorXd model_key_pose(const model::PoseModel& model, const ResolvedKey& key);

}  // namespace posemap::synth
