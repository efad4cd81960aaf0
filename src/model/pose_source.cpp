#include "model/pose_source.h"

#include <algorithm>

#include "base/error.h"
#include "motion/bvh.h"
#include "motion/dataset.h"

namespace posemap::model {

namespace {

void check_same_skeleton(const motion::Skeleton& model, const motion::Skeleton& file,
                         const std::string& path) {
  if (model.joints.size() != file.joints.size())
    fail("{}: the skeleton has {} joints; the model's has {}", path, file.joints.size(),
         model.joints.size());
  for (size_t k = 0; k < model.joints.size(); ++k) {
    const motion::Joint& a = model.joints[k];
    const motion::Joint& b = file.joints[k];
    if (a.name != b.name)
      fail("{}: joint {} is '{}'; the model's is '{}'", path, k + 1, b.name, a.name);
    if (a.channels != b.channels)
      fail("{}: joint '{}' has different channels from the model's", path, a.name);
  }
}

}  // namespace

PoseFromFile read_pose_frame(const PoseModel& model, const std::string& path, int frame) {
  model.require_motion("a pose from a BVH file");
  motion::Clip clip = motion::read_bvh(path);
  check_same_skeleton(model.skeleton(), clip.skeleton, path);
  if (frame < 0) frame += clip.frame_count();
  if (frame < 0 || frame >= clip.frame_count())
    fail("{}: frame {} is out of range (the file has {} frames, 0..{})", path, frame,
         clip.frame_count(), clip.frame_count() - 1);
  // Encode the frame with its neighbours so velocity features (continuous
  // encoding) see the motion around it.
  int a = std::max(0, frame - 1), b = std::min(clip.frame_count(), frame + 2);
  motion::Dataset data;
  data.skeleton = model.skeleton();
  data.frame_time = clip.frame_time;
  data.frames = clip.frames.middleRows(a, b - a);
  data.segments.push_back(motion::Segment{clip.name, 0, b - a, a, 1});
  Eigen::MatrixXd features = model.encoding().encode(data);
  PoseFromFile out;
  out.channels = clip.frames.row(frame);
  out.features = features.row(frame - a);
  return out;
}

}  // namespace posemap::model
