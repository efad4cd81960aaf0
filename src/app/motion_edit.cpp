// Trim and "in place" for a motion's download (motion_edit.h).
#include "app/motion_edit.h"

#include "base/error.h"

namespace posemap::app {

int travelling_joint(const motion::Skeleton& sk, int up_axis) {
  for (std::size_t j = 0; j < sk.joints.size(); ++j)
    for (const motion::Channel c : sk.joints[j].channels)
      if (motion::is_position(c) && motion::channel_axis(c) != up_axis) return static_cast<int>(j);
  return -1;
}

motion::Clip edit_for_download(const motion::Clip& clip, const DownloadEdit& e) {
  const int n = clip.frame_count();
  const int out = e.out < 0 ? n - 1 : e.out;
  if (e.in < 0 || e.in >= n || out >= n || out < e.in)
    fail("frames {} to {} are outside the motion's {} frames (in and out are 0 to {}, in <= out)", e.in, out, n, n - 1);
  motion::Clip c = clip;
  c.frames = clip.frames.middleRows(e.in, out - e.in + 1);
  if (!e.in_place) return c;
  const int j = travelling_joint(c.skeleton, e.up_axis);
  if (j < 0) return c;  // nothing travels
  const motion::Joint& joint = c.skeleton.joints[static_cast<std::size_t>(j)];
  for (std::size_t k = 0; k < joint.channels.size(); ++k) {
    const motion::Channel ch = joint.channels[k];
    if (!motion::is_position(ch) || motion::channel_axis(ch) == e.up_axis) continue;
    const Eigen::Index col = joint.first_channel + static_cast<Eigen::Index>(k);
    c.frames.col(col).setConstant(c.frames(0, col));
  }
  return c;
}

}  // namespace posemap::app
