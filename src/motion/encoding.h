// Pose encodings (method.md §2): a frame of BVH channels <-> a feature row.
//
//   Paper:      every channel in file order, angles in radians as the
//               representative closest to the channel's circular mean over the
//               training set, unwrapped along each clip; constant channels
//               dropped and restored on decode.
//   Continuous: rotations as exponential maps; the root as height plus planar
//               velocity and yaw rate in the heading frame.
//
// An Encoding is fitted once on a dataset (its state: kept channels, constant
// values, circular means, ...) and is then immutable.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "motion/dataset.h"

namespace posemap::motion {

class CompiledSkeleton;
struct LocalPose;

enum class EncodingKind { Paper, Continuous };
std::string encoding_name(EncodingKind kind);
EncodingKind parse_encoding_name(const std::string& name);  // throws Error

// Where a decoded sequence starts: the root's planar position and heading
// (only the continuous encoding needs it; the paper encoding carries the root
// position in its features).
struct RootStart {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double heading = 0.0;  // radians about the vertical axis
};

class Encoding {
 public:
  static Encoding fit(EncodingKind kind, const Dataset& data);

  EncodingKind kind() const;
  int feature_count() const;                          // D
  std::vector<std::string> feature_names() const;     // "Hips.Zrotation", "root.vx", ...

  // N × D features of every row of the dataset (velocities within segments).
  Eigen::MatrixXd encode(const Dataset& data) const;

  // A sequence of feature rows back to BVH frames (degrees, file units);
  // velocity features are integrated from `start`.
  FrameMatrix decode(const Eigen::MatrixXd& features, const RootStart& start = {}) const;

  // Where segment `segment` of `data` starts (world position and heading of
  // the moving root in its first row): decode(encode rows of that segment,
  // root_start(data, segment)) reproduces the segment.
  RootStart root_start(const Dataset& data, int segment) const;

  const Skeleton& skeleton() const;
  // The joint whose motion the continuous encoding stores as height, planar
  // velocity and yaw rate (-1 when the skeleton has none), and the vertical
  // axis (0, 1, 2 for X, Y, Z) it detected.
  int motion_root() const;
  int up_axis() const;

  // One feature row as one frame (channels): the paper encoding restores the
  // root position it encodes; the continuous one puts the root at the origin
  // of the ground plane with zero heading.  For pose maps and single poses.
  Eigen::RowVectorXd decode_pose(const Eigen::RowVectorXd& features) const;
  // The same pose as local joint transforms for `fk` (compiled from
  // skeleton()): FK of `out` gives FK of decode_pose's channels, and the
  // continuous encoding's exp maps become rotation matrices directly,
  // without Euler angles in between (the maps decode every grid cell).
  void decode_pose_local(const Eigen::Ref<const Eigen::RowVectorXd>& features, const CompiledSkeleton& fk,
                         LocalPose& out) const;

  nlohmann::json to_json() const;                      // full precision
  static Encoding from_json(const nlohmann::json& j);  // throws Error naming the field

 private:
  struct State;
  std::shared_ptr<const State> state_;
};

// Rotation helpers (also used by the sample generator).  `axes` lists the
// three distinct rotation axes in channel order: R = R_a0(e0) R_a1(e1) R_a2(e2).
Eigen::Matrix3d euler_to_matrix(const std::array<int, 3>& axes, const Eigen::Vector3d& radians);
// The Euler angles (radians) of R in that order: of the two solutions and
// their 2π shifts, the one closest to `near`.  Exact also at gimbal lock.
Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& r, const std::array<int, 3>& axes,
                                const Eigen::Vector3d& near = Eigen::Vector3d::Zero());
// Exponential map: rotation vector (axis × angle) <-> matrix.  log_rotation
// returns, of the equivalent vectors (θ + 2πk)·n, the one closest to `near`.
Eigen::Matrix3d exp_rotation(const Eigen::Vector3d& v);
// exp_rotation of n vectors (v: 3n values, x y z of each in turn) into
// out[0..n), bit for bit: the series runs across the vectors at once, so
// their chains of multiply-adds overlap instead of waiting on each other.
void exp_rotations(const double* v, int n, Eigen::Matrix3d* out);
Eigen::Vector3d log_rotation(const Eigen::Matrix3d& r, const Eigen::Vector3d& near = Eigen::Vector3d::Zero());

}  // namespace posemap::motion
