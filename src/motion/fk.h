// Forward kinematics: local transform of a joint is T(offset or position) · R,
// R composed in the listed channel order; world = parent world · local.
#pragma once

#include <vector>

#include "motion/skeleton.h"

namespace posemap::motion {

struct WorldPose {
  std::vector<Eigen::Vector3d> position;  // one per joint (End Sites included)
  std::vector<Eigen::Matrix3d> rotation;  // world orientation of each joint
};

// The local translation of a joint in one frame (OFFSET combined with its
// position channels according to the skeleton's PositionReading).
Eigen::Vector3d local_translation(const Skeleton& skeleton, int joint, const double* frame);

// World pose of one frame (a row of skeleton.channel_count values), by the
// FK runtime (fk_runtime.h); for many frames keep a CompiledSkeleton.
void forward_kinematics(const Skeleton& skeleton, const double* frame, WorldPose& out);

// World positions only, for every frame: result[f][j].
std::vector<std::vector<Eigen::Vector3d>> world_positions(const Clip& clip);

// The skeleton's size for tolerances: the largest distance between two joints
// in the rest pose (all channels zero, OFFSETs only); at least 1e-9.  Above
// 4096 joints, the rest pose's bounding-box diagonal instead (linear time).
double skeleton_size(const Skeleton& skeleton);

}  // namespace posemap::motion
