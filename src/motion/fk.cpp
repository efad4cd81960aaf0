#include "motion/fk.h"

#include "motion/fk_runtime.h"

#include <algorithm>

namespace posemap::motion {

Eigen::Vector3d local_translation(const Skeleton& skeleton, int j, const double* frame) {
  const Joint& joint = skeleton.joints[static_cast<size_t>(j)];
  Eigen::Vector3d t = joint.offset;
  bool replaced = false;
  for (size_t c = 0; c < joint.channels.size(); ++c) {
    Channel ch = joint.channels[c];
    if (!is_position(ch)) continue;
    if (skeleton.position_reading == PositionReading::Replace && !replaced) {
      // Replace reading: the position channels stand for the OFFSET.  An axis
      // with no channel keeps its OFFSET value.
      replaced = true;
      for (size_t k = 0; k < joint.channels.size(); ++k)
        if (is_position(joint.channels[k])) t[channel_axis(joint.channels[k])] = 0.0;
    }
    t[channel_axis(ch)] += frame[joint.first_channel + static_cast<int>(c)];
  }
  return t;
}

void forward_kinematics(const Skeleton& skeleton, const double* frame, WorldPose& out) {
  CompiledSkeleton(skeleton).world(frame, out.position, out.rotation);
}

std::vector<std::vector<Eigen::Vector3d>> world_positions(const Clip& clip) {
  std::vector<std::vector<Eigen::Vector3d>> result(static_cast<size_t>(clip.frame_count()));
  const CompiledSkeleton fk(clip.skeleton);
  WorldPose pose;
  for (int f = 0; f < clip.frame_count(); ++f) {
    fk.world(clip.frames.row(f).data(), pose.position, pose.rotation);
    result[static_cast<size_t>(f)] = pose.position;
  }
  return result;
}

double skeleton_size(const Skeleton& skeleton) {
  std::vector<double> zeros(static_cast<size_t>(std::max(skeleton.channel_count, 1)), 0.0);
  Skeleton rest = skeleton;
  rest.position_reading = PositionReading::Add;  // zero channels: OFFSETs only
  WorldPose pose;
  forward_kinematics(rest, zeros.data(), pose);
  double best = 0.0;
  if (pose.position.size() > 4096) {
    // Not a real rig; keep this linear: the bounding-box diagonal (at most
    // sqrt(3) times the largest distance).
    Eigen::Vector3d lo = pose.position[0], hi = pose.position[0];
    for (const Eigen::Vector3d& p : pose.position) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    return std::max((hi - lo).norm(), 1e-9);
  }
  for (size_t a = 0; a < pose.position.size(); ++a)
    for (size_t b = a + 1; b < pose.position.size(); ++b)
      best = std::max(best, (pose.position[a] - pose.position[b]).norm());
  return std::max(best, 1e-9);
}

}  // namespace posemap::motion
