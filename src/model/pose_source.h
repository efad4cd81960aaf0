// Poses from BVH files for a model: the one place above motion/ where a
// file is read to give a pose in the model's features (base poses and keys
// `pose:FILE.bvh:FRAME`), so maps/ and synth/ never reach the BVH reader.
#pragma once

#include <Eigen/Core>

#include <string>

#include "model/pose_model.h"

namespace posemap::model {

// Reads frame FRAME of a BVH file (negative: from the end), checks it is on
// the model's skeleton (same joint names and channels; throws Error naming
// the first difference) and returns its channel row and its feature row (the
// model's encoding, with the neighbouring frames for velocity features).
struct PoseFromFile {
  Eigen::RowVectorXd channels;
  Eigen::RowVectorXd features;
};
PoseFromFile read_pose_frame(const PoseModel& model, const std::string& path, int frame);

}  // namespace posemap::model
