// The encoding's internal state (motion/encoding.h keeps it behind a
// pointer): shared by encoding.cpp (fit, encode, decode) and encoding_json.cpp
// (the model file's "encoding" object).  Not for use outside src/motion.
#pragma once

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "motion/dataset.h"
#include "motion/encoding.h"
#include "motion/fk.h"

namespace posemap::motion {
namespace encoding_detail {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
// A feature whose range over the training set is below this is constant
// (method.md §2): dropped before training, restored on decode.
constexpr double kConstantRange = 1e-9;

inline double wrap(double x) { return x - kTwoPi * std::round(x / kTwoPi); }  // into [-π, π]
inline double nearest(double x, double ref) { return x + kTwoPi * std::round((ref - x) / kTwoPi); }

// How the continuous encoding stores one joint's rotation channels.
enum class RotationMode { None, ExpMap, Angles };

enum class FeatureType { Position, Angle, Exp, RootHeight, RootVelocity, RootYawRate, RootTilt };

struct RawFeature {
  FeatureType type;
  int joint = -1;
  int column = -1;  // frame column (Position, Angle)
  int comp = 0;     // component (Exp, RootTilt: 0..2; RootVelocity: 0, 1 = ground axes)
  std::string name;
};

// The three rotation axes of a joint with exactly three rotation channels on
// distinct axes, and their columns.
inline bool euler_axes(const Joint& j, std::array<int, 3>& axes, std::array<int, 3>& cols) {
  int n = 0;
  for (size_t c = 0; c < j.channels.size(); ++c) {
    if (!is_rotation(j.channels[c])) continue;
    if (n == 3) return false;
    axes[static_cast<size_t>(n)] = channel_axis(j.channels[c]);
    cols[static_cast<size_t>(n)] = j.first_channel + static_cast<int>(c);
    ++n;
  }
  return n == 3 && axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2];
}

inline int rotation_channel_count(const Joint& j) {
  return static_cast<int>(std::count_if(j.channels.begin(), j.channels.end(), is_rotation));
}

// Three position channels, one per axis: the joint can carry the root motion.
inline bool has_full_position(const Joint& j) {
  int mask = 0;
  for (Channel c : j.channels)
    if (is_position(c)) {
      int bit = 1 << channel_axis(c);
      if (mask & bit) return false;
      mask |= bit;
    }
  return mask == 7;
}

inline Eigen::Matrix3d yaw_matrix(int up, double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(up)).toRotationMatrix();
}

inline const char* axis_letter(int a) { return a == 0 ? "x" : a == 1 ? "y" : "z"; }

}  // namespace encoding_detail

using namespace encoding_detail;

struct Encoding::State {
  EncodingKind kind = EncodingKind::Paper;
  Skeleton skeleton;
  double frame_time = 1.0 / 30.0;
  std::vector<double> channel_mean;  // circular mean (radians) of each rotation channel; 0 for positions
  // Continuous encoding only.
  int motion_root = -1;
  int up_axis = 1;
  int heading_axis = 2;                        // the root's local axis whose ground projection is the heading
  std::vector<Eigen::Vector3d> exp_reference;  // per joint: where each segment's exp map starts near
  // Features.
  std::vector<int> kept;          // raw feature indices kept, ascending
  std::vector<double> constant;   // per raw feature: the value restored when dropped

  // Derived from the above (not serialised).
  std::vector<RotationMode> mode;  // per joint
  std::vector<RawFeature> raw;
  // Indices into raw, for decode_pose_local (the maps run it on every cell):
  // the Position and Angle features, each exp-map joint's first component,
  // and the root height (-1: none).
  std::vector<int> channel_features;
  std::vector<int> exp_features;
  int root_height_feature = -1;

  int ground1() const { return (up_axis + 1) % 3; }
  int ground2() const { return (up_axis + 2) % 3; }

  void build_layout() {
    const auto& joints = skeleton.joints;
    mode.assign(joints.size(), RotationMode::None);
    raw.clear();
    for (size_t jj = 0; jj < joints.size(); ++jj) {
      const Joint& j = joints[jj];
      int ji = static_cast<int>(jj);
      if (kind == EncodingKind::Paper) {
        for (size_t c = 0; c < j.channels.size(); ++c) {
          int col = j.first_channel + static_cast<int>(c);
          raw.push_back({is_rotation(j.channels[c]) ? FeatureType::Angle : FeatureType::Position, ji, col, 0,
                         fmt::format("{}.{}", j.name, channel_name(j.channels[c]))});
        }
        continue;
      }
      std::array<int, 3> axes{}, cols{};
      if (rotation_channel_count(j) > 0) mode[jj] = euler_axes(j, axes, cols) ? RotationMode::ExpMap : RotationMode::Angles;
      if (ji == motion_root) {
        raw.push_back({FeatureType::RootHeight, ji, -1, 0, "root.height"});
        raw.push_back({FeatureType::RootVelocity, ji, -1, 0, fmt::format("root.v{}", axis_letter(ground1()))});
        raw.push_back({FeatureType::RootVelocity, ji, -1, 1, fmt::format("root.v{}", axis_letter(ground2()))});
        raw.push_back({FeatureType::RootYawRate, ji, -1, 0, "root.yaw_rate"});
        for (int c = 0; c < 3; ++c)
          raw.push_back({FeatureType::RootTilt, ji, -1, c, fmt::format("{}.tilt_{}", j.name, axis_letter(c))});
        continue;
      }
      for (size_t c = 0; c < j.channels.size(); ++c)
        if (is_position(j.channels[c]))
          raw.push_back({FeatureType::Position, ji, j.first_channel + static_cast<int>(c), 0,
                         fmt::format("{}.{}", j.name, channel_name(j.channels[c]))});
      if (mode[jj] == RotationMode::ExpMap) {
        for (int c = 0; c < 3; ++c)
          raw.push_back({FeatureType::Exp, ji, -1, c, fmt::format("{}.exp_{}", j.name, axis_letter(c))});
      } else if (mode[jj] == RotationMode::Angles) {
        for (size_t c = 0; c < j.channels.size(); ++c)
          if (is_rotation(j.channels[c]))
            raw.push_back({FeatureType::Angle, ji, j.first_channel + static_cast<int>(c), 0,
                           fmt::format("{}.{}", j.name, channel_name(j.channels[c]))});
      }
    }
    channel_features.clear();
    exp_features.clear();
    root_height_feature = -1;
    for (size_t fi = 0; fi < raw.size(); ++fi) {
      const RawFeature& f = raw[fi];
      if (f.type == FeatureType::Position || f.type == FeatureType::Angle) channel_features.push_back(static_cast<int>(fi));
      if (f.type == FeatureType::Exp && f.comp == 0) exp_features.push_back(static_cast<int>(fi));
      if (f.type == FeatureType::RootHeight) root_height_feature = static_cast<int>(fi);
    }
  }

  double heading(const Eigen::Matrix3d& world_rot) const {
    Eigen::Vector3d h = world_rot.col(heading_axis);
    return std::atan2(h[ground2()], h[ground1()]);
  }

  // The local rotation of joint j in one frame (radians from degrees).
  Eigen::Matrix3d local_rotation(int j, const double* frame) const {
    return joint_rotation(skeleton.joints[static_cast<size_t>(j)], frame);
  }

  // Fitting: the circular mean of every rotation channel; for the
  // continuous encoding, the moving root, the up and heading axes and where
  // each joint's exp maps start.
  void fit_channel_means(const Dataset& data);
  void fit_continuous(const Dataset& data);

  // N × raw features of every row (segments handled separately).
  Eigen::MatrixXd raw_features(const Dataset& data) const;
  // One row of raw features -> one frame.  `pos`/`psi` are the root's ground
  // position and heading for this row; `prev` holds the previous decoded
  // angles (radians, per channel) and is updated.
  void decode_row(const double* raw_row, const Eigen::Vector3d& pos, double psi, std::vector<double>& prev,
                  double* frame) const;
};

}  // namespace posemap::motion
