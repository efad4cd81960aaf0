#include "motion/compared_joints.h"

namespace posemap::motion {

ComparedJoints::ComparedJoints(const Skeleton& skeleton)
    : ComparedJoints(skeleton, skeleton.joints.empty() ? -1 : pelvis_joint(skeleton)) {}

ComparedJoints::ComparedJoints(const Skeleton& s, int top) : fk_(s), slot_(s.joints.size(), -1) {
  // Parents come before their children (depth-first), so one pass marks the subtree.
  std::vector<char> below(s.joints.size(), top < 0 ? 1 : 0);
  if (top >= 0 && static_cast<size_t>(top) < s.joints.size()) below[static_cast<size_t>(top)] = 1;
  for (size_t j = 0; j < s.joints.size(); ++j) {
    const int p = s.joints[j].parent;
    if (p >= 0 && below[static_cast<size_t>(p)]) below[j] = 1;
    if (below[j] && !s.joints[j].end_site) {
      slot_[j] = static_cast<int>(joints_.size());
      joints_.push_back(static_cast<int>(j));
    }
  }
}

void ComparedJoints::positions(const double* channels, Eigen::MatrixX3d& out) {
  out.resize(count(), 3);
  fk_.normalized(channels, false, position_, rotation_, [&](int k, const Eigen::Vector3d& p) {
    if (const int i = slot_[static_cast<size_t>(k)]; i >= 0) out.row(i) = p.transpose();
  });
}

}  // namespace posemap::motion
