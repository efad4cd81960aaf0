// The joints two poses are compared by (the inverse mapping's joint guard,
// model/projection.cpp, and the held-out evaluation, model/heldout.cpp):
// the subtree of one joint, End Sites left out, at their world positions
// with the pelvis at the origin and the heading removed
// (CompiledSkeleton::normalized).  By default the subtree is the pelvis's: a
// root above it only carries the world position, which a comparison of
// poses leaves out.
#pragma once

#include <Eigen/Core>

#include <vector>

#include "motion/fk_runtime.h"
#include "motion/skeleton.h"

namespace posemap::motion {

class ComparedJoints {
 public:
  // The pelvis's subtree (pelvis_joint).
  explicit ComparedJoints(const Skeleton& skeleton);
  // The subtree of joint `top` (top included); top < 0: every joint.
  ComparedJoints(const Skeleton& skeleton, int top);

  // The joints compared, in the skeleton's (depth-first) order.
  const std::vector<int>& joints() const { return joints_; }
  int count() const { return static_cast<int>(joints_.size()); }

  // Their positions for one channel row (channel_count values): out.row(i)
  // is joints()[i]'s.  Uses the object's buffers: one thread at a time.
  void positions(const double* channels, Eigen::MatrixX3d& out);

 private:
  CompiledSkeleton fk_;
  std::vector<int> joints_;
  std::vector<Eigen::Vector3d> position_;
  std::vector<Eigen::Matrix3d> rotation_;
  std::vector<int> slot_;  // joint -> row of out, or -1
};

}  // namespace posemap::motion
