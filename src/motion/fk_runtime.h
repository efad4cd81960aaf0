// The one forward-kinematics runtime (ozz-animation's
// LocalToModelJob is the model): a skeleton compiled once into flat arrays
// (parent index, OFFSET, the columns and axes of its channels, in the
// depth-first order of the joints) and a job over one frame that writes
// world positions and rotations into caller-owned buffers, so the 512×512
// grid of the pose maps and a clip's frames both run it without allocating.
// motion::forward_kinematics (fk.h) runs the same code.
#pragma once

#include <Eigen/Core>

#include <vector>

#include "motion/skeleton.h"

namespace posemap::motion {

// The pelvis used as the origin of comparisons: the root, or the first
// joint below it that has more than one child (a root joint above the hips
// that only carries the world position is skipped).
int pelvis_joint(const Skeleton& skeleton);

// One frame as local joint transforms, what FK composes: translation = the
// OFFSET with the position channels applied, rotation = the rotation channels
// in their listed order (identity at End Sites).  An encoding can write it
// directly (Encoding::decode_pose_local) where its features are rotations.
struct LocalPose {
  std::vector<Eigen::Vector3d> translation;
  std::vector<Eigen::Matrix3d> rotation;
};

class CompiledSkeleton {
 public:
  explicit CompiledSkeleton(const Skeleton& skeleton);

  int joint_count() const { return static_cast<int>(joints_.size()); }
  int pelvis() const { return pelvis_; }

  // World positions and orientations of one frame (a row of channel_count
  // values): local = T(OFFSET, position channels) · R(rotation channels in
  // their listed order), world = parent world · local.  End Sites get their
  // parent's orientation.  The buffers are resized to joint_count().
  void world(const double* frame, std::vector<Eigen::Vector3d>& position,
             std::vector<Eigen::Matrix3d>& rotation) const;
  // The same in two steps: a frame's local transforms, and world transforms
  // from local ones (world = parent world · local).
  void local(const double* frame, LocalPose& out) const;
  void world(const LocalPose& local, std::vector<Eigen::Vector3d>& position,
             std::vector<Eigen::Matrix3d>& rotation) const;

  // World positions with the pelvis moved to the origin and, unless
  // keep_heading, the pelvis's heading (its twist about the vertical axis)
  // removed; out(k, p) is called for every joint in order.
  // normalized() for rows [r0, r1) of `frames` into rows [r0, r1) of out
  // (frames.rows() × 3·joint_count(), column-major: joint k's x, y, z in
  // columns 3k..3k+2, the layout the maps read a part's joints from).
  void normalized_rows(const FrameMatrix& frames, Eigen::Index r0, Eigen::Index r1, bool keep_heading,
                       Eigen::MatrixXd& out) const;
  template <typename Out>
  void normalized(const double* frame, bool keep_heading, std::vector<Eigen::Vector3d>& position,
                  std::vector<Eigen::Matrix3d>& rotation, Out&& out) const {
    world(frame, position, rotation);
    normalize(keep_heading, position, rotation, out);
  }
  template <typename Out>
  void normalized(const LocalPose& local, bool keep_heading, std::vector<Eigen::Vector3d>& position,
                  std::vector<Eigen::Matrix3d>& rotation, Out&& out) const {
    world(local, position, rotation);
    normalize(keep_heading, position, rotation, out);
  }

 private:
  struct J {
    int parent;
    bool end_site;
    Eigen::Vector3d offset;
    int pos_col[3];  // column of the X/Y/Z position channel, -1 if none
    int rot_axis[6];
    int rot_col[6];
    int rot_count;
  };
  // Ry(−θ) for the heading θ of `pelvis_rotation` (identity when kept).
  static Eigen::Matrix3d heading_undo(const Eigen::Matrix3d& pelvis_rotation, bool keep_heading);
  template <typename Out>
  void normalize(bool keep_heading, const std::vector<Eigen::Vector3d>& position,
                 const std::vector<Eigen::Matrix3d>& rotation, Out& out) const {
    const Eigen::Matrix3d undo = heading_undo(rotation[static_cast<size_t>(pelvis_)], keep_heading);
    const Eigen::Vector3d origin = position[static_cast<size_t>(pelvis_)];
    for (size_t k = 0; k < position.size(); ++k) out(static_cast<int>(k), Eigen::Vector3d(undo * (position[k] - origin)));
  }
  Eigen::Vector3d translation(const J& j, const double* frame) const;

  std::vector<J> joints_;
  bool replace_ = false;
  int pelvis_ = 0;
};

// Per joint, the box its positions span over the rows of a column-major
// N × 3J matrix (normalized_rows' layout) and its largest distance from the
// origin there (the pelvis, for normalised positions).
struct PositionRanges {
  std::vector<Eigen::Vector3d> lo, hi;
  std::vector<double> max_norm;
};
PositionRanges position_ranges(const Eigen::MatrixXd& positions);
PositionRanges position_ranges(const Eigen::MatrixXf& positions);

// Normalised world positions of one channel row (CompiledSkeleton::
// normalized), J × 3.  Compiles the skeleton: for many rows, keep a
// CompiledSkeleton.
Eigen::MatrixX3d normalized_positions(const Skeleton& skeleton, const double* channels, bool keep_heading);

}  // namespace posemap::motion
