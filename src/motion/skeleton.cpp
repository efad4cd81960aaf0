#include "motion/skeleton.h"

#include <numbers>

namespace posemap::motion {

std::string_view channel_name(Channel c) {
  switch (c) {
    case Channel::Xposition: return "Xposition";
    case Channel::Yposition: return "Yposition";
    case Channel::Zposition: return "Zposition";
    case Channel::Xrotation: return "Xrotation";
    case Channel::Yrotation: return "Yrotation";
    case Channel::Zrotation: return "Zrotation";
  }
  return "?";
}

int Skeleton::find(std::string_view name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

int Skeleton::only_child(int j) const {
  int child = -1;
  for (size_t k = 0; k < joints.size(); ++k) {
    if (joints[k].parent != j || joints[k].end_site) continue;
    if (child >= 0) return -1;
    child = static_cast<int>(k);
  }
  return child;
}

std::vector<int> Skeleton::subtree(int j) const {
  std::vector<int> out{j};
  for (size_t i = 0; i < out.size(); ++i)
    for (size_t k = 0; k < joints.size(); ++k)
      if (joints[k].parent == out[i]) out.push_back(static_cast<int>(k));
  return out;
}

Eigen::Matrix3d joint_rotation(const Joint& joint, const double* frame) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  constexpr double kDeg = std::numbers::pi / 180.0;
  for (size_t c = 0; c < joint.channels.size(); ++c) {
    Channel ch = joint.channels[c];
    if (!is_rotation(ch)) continue;
    double a = frame[joint.first_channel + static_cast<int>(c)] * kDeg;
    r = r * Eigen::AngleAxisd(a, Eigen::Vector3d::Unit(channel_axis(ch))).toRotationMatrix();
  }
  return r;
}

}  // namespace posemap::motion
