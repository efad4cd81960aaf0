#include "motion/encoding.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "base/error.h"
#include "motion/fk.h"

namespace posemap::motion {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
// A feature whose range over the training set is below this is constant
// (method.md §2): dropped before training, restored on decode.
constexpr double kConstantRange = 1e-9;

double wrap(double x) { return x - kTwoPi * std::round(x / kTwoPi); }  // into [-π, π]
double nearest(double x, double ref) { return x + kTwoPi * std::round((ref - x) / kTwoPi); }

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
bool euler_axes(const Joint& j, std::array<int, 3>& axes, std::array<int, 3>& cols) {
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

int rotation_channel_count(const Joint& j) {
  return static_cast<int>(std::count_if(j.channels.begin(), j.channels.end(), is_rotation));
}

// Three position channels, one per axis: the joint can carry the root motion.
bool has_full_position(const Joint& j) {
  int mask = 0;
  for (Channel c : j.channels)
    if (is_position(c)) {
      int bit = 1 << channel_axis(c);
      if (mask & bit) return false;
      mask |= bit;
    }
  return mask == 7;
}

Eigen::Matrix3d yaw_matrix(int up, double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(up)).toRotationMatrix();
}

const char* axis_letter(int a) { return a == 0 ? "x" : a == 1 ? "y" : "z"; }

}  // namespace

// ---------------------------------------------------------------------------
// Rotation helpers

Eigen::Matrix3d euler_to_matrix(const std::array<int, 3>& axes, const Eigen::Vector3d& e) {
  return (Eigen::AngleAxisd(e[0], Eigen::Vector3d::Unit(axes[0])) *
          Eigen::AngleAxisd(e[1], Eigen::Vector3d::Unit(axes[1])) *
          Eigen::AngleAxisd(e[2], Eigen::Vector3d::Unit(axes[2])))
      .toRotationMatrix();
}

Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& r, const std::array<int, 3>& axes, const Eigen::Vector3d& near) {
  const int i = axes[0], j = axes[1], k = axes[2];
  // +1 when (i, j, k) is a cyclic permutation of (x, y, z).
  const double e = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  // First angle and the middle one from well-conditioned entries; the last
  // from what remains after removing the first two, so the composition
  // reproduces R to rounding even at gimbal lock.
  double a = std::atan2(-e * r(j, k), r(k, k));
  double b = std::atan2(e * r(i, k), std::sqrt(r(i, i) * r(i, i) + r(i, j) * r(i, j)));
  Eigen::Matrix3d rest = (Eigen::AngleAxisd(a, Eigen::Vector3d::Unit(i)) * Eigen::AngleAxisd(b, Eigen::Vector3d::Unit(j)))
                             .toRotationMatrix()
                             .transpose() *
                         r;
  int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
  double c = std::atan2(rest(k2, k1), rest(k1, k1));
  // The other solution: R_i(a+π) R_j(π−b) R_k(c+π) is the same rotation.
  Eigen::Vector3d s1(nearest(a, near[0]), nearest(b, near[1]), nearest(c, near[2]));
  Eigen::Vector3d s2(nearest(a + kPi, near[0]), nearest(kPi - b, near[1]), nearest(c + kPi, near[2]));
  return (s1 - near).squaredNorm() <= (s2 - near).squaredNorm() ? s1 : s2;
}

Eigen::Matrix3d exp_rotation(const Eigen::Vector3d& v) {
  double theta = v.norm();
  // sin(θ/2)/θ, by its series where θ is tiny.
  double s = theta < 1e-8 ? 0.5 - theta * theta / 48.0 : std::sin(0.5 * theta) / theta;
  Eigen::Quaterniond q(std::cos(0.5 * theta), s * v.x(), s * v.y(), s * v.z());
  return q.toRotationMatrix();
}

Eigen::Vector3d log_rotation(const Eigen::Matrix3d& r, const Eigen::Vector3d& near) {
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  Eigen::Vector3d u = q.vec();
  double s = u.norm();
  if (s < 1e-12) {
    // Identity: the equivalent vectors are 2πk·n for any axis n.
    double rn = near.norm();
    if (rn < kPi) return 2.0 * u;
    return near / rn * (kTwoPi * std::round(rn / kTwoPi));
  }
  double theta = 2.0 * std::atan2(s, q.w());  // in [0, π]
  Eigen::Vector3d n = u / s;
  // The π flip: (θ + 2πk)·n are all the same rotation; keep the one nearest
  // `near` (the previous frame), so a rotation passing through π stays
  // continuous instead of jumping from +π·n to −π·n.
  double k = std::round((n.dot(near) - theta) / kTwoPi);
  return (theta + kTwoPi * k) * n;
}

// ---------------------------------------------------------------------------

std::string encoding_name(EncodingKind kind) { return kind == EncodingKind::Paper ? "paper" : "continuous"; }

EncodingKind parse_encoding_name(const std::string& name) {
  if (name == "paper") return EncodingKind::Paper;
  if (name == "continuous") return EncodingKind::Continuous;
  fail("unknown encoding '{}' (expected 'paper' or 'continuous')", name);
}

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
  }

  double heading(const Eigen::Matrix3d& world_rot) const {
    Eigen::Vector3d h = world_rot.col(heading_axis);
    return std::atan2(h[ground2()], h[ground1()]);
  }

  // The local rotation of joint j in one frame (radians from degrees).
  Eigen::Matrix3d local_rotation(int j, const double* frame) const {
    return joint_rotation(skeleton.joints[static_cast<size_t>(j)], frame);
  }

  // N × raw features of every row (segments handled separately).
  Eigen::MatrixXd raw_features(const Dataset& data) const;
  // One row of raw features -> one frame.  `pos`/`psi` are the root's ground
  // position and heading for this row; `prev` holds the previous decoded
  // angles (radians, per channel) and is updated.
  void decode_row(const double* raw_row, const Eigen::Vector3d& pos, double psi, std::vector<double>& prev,
                  double* frame) const;
};

Eigen::MatrixXd Encoding::State::raw_features(const Dataset& data) const {
  const int n = data.rows();
  const int d = static_cast<int>(raw.size());
  Eigen::MatrixXd out(n, d);
  if (data.frames.cols() != skeleton.channel_count)
    fail("dataset has {} channels per row but the encoding was fitted on {}", data.frames.cols(), skeleton.channel_count);
  // Precompute world transforms of the motion root, and local rotations.
  WorldPose pose;
  std::vector<Eigen::Matrix3d> root_rot;
  std::vector<Eigen::Vector3d> root_pos;
  if (motion_root >= 0) {
    root_rot.resize(static_cast<size_t>(n));
    root_pos.resize(static_cast<size_t>(n));
    for (int r = 0; r < n; ++r) {
      forward_kinematics(skeleton, data.frames.row(r).data(), pose);
      root_rot[static_cast<size_t>(r)] = pose.rotation[static_cast<size_t>(motion_root)];
      root_pos[static_cast<size_t>(r)] = pose.position[static_cast<size_t>(motion_root)];
    }
  }
  const double dt = frame_time;
  for (const Segment& seg : data.segments) {
    const int r0 = seg.first_row, r1 = seg.first_row + seg.rows;
    for (size_t fi = 0; fi < raw.size(); ++fi) {
      const RawFeature& f = raw[fi];
      const int col = static_cast<int>(fi);
      switch (f.type) {
        case FeatureType::Position:
          for (int r = r0; r < r1; ++r) out(r, col) = data.frames(r, f.column);
          break;
        case FeatureType::Angle: {
          // Unwrap along the segment, then shift the whole segment by 2πk so
          // its mean is the representative closest to the circular mean:
          // a channel hovering at ±180° stays one cluster (method.md §2).
          double prev = 0.0, sum = 0.0;
          for (int r = r0; r < r1; ++r) {
            double a = data.frames(r, f.column) * kDeg;
            double v = r == r0 ? a : prev + wrap(a - prev);
            out(r, col) = v;
            prev = v;
            sum += v;
          }
          double mean = sum / seg.rows;
          double shift = kTwoPi * std::round((channel_mean[static_cast<size_t>(f.column)] - mean) / kTwoPi);
          for (int r = r0; r < r1; ++r) out(r, col) += shift;
          break;
        }
        case FeatureType::Exp: {
          if (f.comp != 0) break;  // the three components are filled together
          Eigen::Vector3d prev = exp_reference[static_cast<size_t>(f.joint)];
          for (int r = r0; r < r1; ++r) {
            Eigen::Vector3d v = log_rotation(local_rotation(f.joint, data.frames.row(r).data()), prev);
            out.block<1, 3>(r, col) = v.transpose();
            prev = v;
          }
          break;
        }
        case FeatureType::RootHeight:
          for (int r = r0; r < r1; ++r) out(r, col) = root_pos[static_cast<size_t>(r)][up_axis];
          break;
        case FeatureType::RootVelocity:
        case FeatureType::RootYawRate: {
          // Forward differences within the segment, in the heading frame of
          // the earlier row, per second; the last row repeats the one before.
          for (int r = r0; r < r1; ++r) {
            int a = r, b = r + 1;
            if (b >= r1) {
              a = r - 1;
              b = r;
            }
            double v = 0.0;
            if (a >= r0) {
              const auto ua = static_cast<size_t>(a), ub = static_cast<size_t>(b);
              double psi_a = heading(root_rot[ua]);
              if (f.type == FeatureType::RootYawRate) {
                v = wrap(heading(root_rot[ub]) - psi_a) / dt;
              } else {
                Eigen::Vector3d local = yaw_matrix(up_axis, -psi_a) * (root_pos[ub] - root_pos[ua]);
                v = local[f.comp == 0 ? ground1() : ground2()] / dt;
              }
            }
            out(r, col) = v;
          }
          break;
        }
        case FeatureType::RootTilt: {
          if (f.comp != 0) break;
          Eigen::Vector3d prev = exp_reference[static_cast<size_t>(f.joint)];
          for (int r = r0; r < r1; ++r) {
            const auto ur = static_cast<size_t>(r);
            Eigen::Matrix3d tilt = yaw_matrix(up_axis, -heading(root_rot[ur])) * root_rot[ur];
            Eigen::Vector3d v = log_rotation(tilt, prev);
            out.block<1, 3>(r, col) = v.transpose();
            prev = v;
          }
          break;
        }
      }
    }
  }
  return out;
}

void Encoding::State::decode_row(const double* x, const Eigen::Vector3d& pos, double psi, std::vector<double>& prev,
                                 double* frame) const {
  const auto& joints = skeleton.joints;
  for (size_t fi = 0; fi < raw.size(); ++fi) {
    const RawFeature& f = raw[fi];
    if (f.type == FeatureType::Position) frame[f.column] = x[fi];
    if (f.type == FeatureType::Angle) {
      frame[f.column] = x[fi] / kDeg;
      prev[static_cast<size_t>(f.column)] = x[fi];
    }
    if (f.type == FeatureType::Exp && f.comp == 0) {
      const Joint& j = joints[static_cast<size_t>(f.joint)];
      std::array<int, 3> axes{}, cols{};
      euler_axes(j, axes, cols);
      Eigen::Vector3d near(prev[static_cast<size_t>(cols[0])], prev[static_cast<size_t>(cols[1])],
                           prev[static_cast<size_t>(cols[2])]);
      Eigen::Vector3d e = matrix_to_euler(exp_rotation(Eigen::Vector3d(x[fi], x[fi + 1], x[fi + 2])), axes, near);
      for (size_t c = 0; c < 3; ++c) {
        frame[cols[c]] = e[static_cast<Eigen::Index>(c)] / kDeg;
        prev[static_cast<size_t>(cols[c])] = e[static_cast<Eigen::Index>(c)];
      }
    }
  }
  if (motion_root < 0) return;
  // The moving root last: its parent's world transform comes from the
  // channels decoded above (ancestors come first in depth-first order).
  const Joint& j = joints[static_cast<size_t>(motion_root)];
  size_t base = 0;
  while (raw[base].type != FeatureType::RootHeight) ++base;
  Eigen::Vector3d tilt(x[base + 4], x[base + 5], x[base + 6]);
  Eigen::Matrix3d world_rot = yaw_matrix(up_axis, psi) * exp_rotation(tilt);
  Eigen::Vector3d world_pos = pos;
  world_pos[up_axis] = x[base];
  Eigen::Matrix3d parent_rot = Eigen::Matrix3d::Identity();
  Eigen::Vector3d parent_pos = Eigen::Vector3d::Zero();
  if (j.parent >= 0) {
    WorldPose pose;
    forward_kinematics(skeleton, frame, pose);
    parent_rot = pose.rotation[static_cast<size_t>(j.parent)];
    parent_pos = pose.position[static_cast<size_t>(j.parent)];
  }
  Eigen::Vector3d t = parent_rot.transpose() * (world_pos - parent_pos);
  Eigen::Matrix3d local = parent_rot.transpose() * world_rot;
  if (skeleton.position_reading == PositionReading::Add) t -= j.offset;
  for (size_t c = 0; c < j.channels.size(); ++c)
    if (is_position(j.channels[c])) frame[j.first_channel + static_cast<int>(c)] = t[channel_axis(j.channels[c])];
  std::array<int, 3> axes{}, cols{};
  euler_axes(j, axes, cols);
  Eigen::Vector3d near(prev[static_cast<size_t>(cols[0])], prev[static_cast<size_t>(cols[1])],
                       prev[static_cast<size_t>(cols[2])]);
  Eigen::Vector3d e = matrix_to_euler(local, axes, near);
  for (size_t c = 0; c < 3; ++c) {
    frame[cols[c]] = e[static_cast<Eigen::Index>(c)] / kDeg;
    prev[static_cast<size_t>(cols[c])] = e[static_cast<Eigen::Index>(c)];
  }
}

Encoding Encoding::fit(EncodingKind kind, const Dataset& data) {
  if (data.rows() == 0) fail("cannot fit an encoding on a dataset with no frames");
  if (data.frames.cols() != data.skeleton.channel_count)
    fail("dataset has {} values per row but its skeleton declares {} channels", data.frames.cols(),
         data.skeleton.channel_count);
  if (!(data.frame_time > 0.0)) fail("dataset frame time must be positive (got {})", data.frame_time);
  auto st = std::make_shared<State>();
  st->kind = kind;
  st->skeleton = data.skeleton;
  st->frame_time = data.frame_time;
  const int n = data.rows();
  const auto& joints = st->skeleton.joints;

  st->channel_mean.assign(static_cast<size_t>(data.skeleton.channel_count), 0.0);
  for (const Joint& j : joints)
    for (size_t c = 0; c < j.channels.size(); ++c) {
      if (!is_rotation(j.channels[c])) continue;
      int col = j.first_channel + static_cast<int>(c);
      double s = 0.0, co = 0.0;
      for (int r = 0; r < n; ++r) {
        s += std::sin(data.frames(r, col) * kDeg);
        co += std::cos(data.frames(r, col) * kDeg);
      }
      st->channel_mean[static_cast<size_t>(col)] = (std::abs(s) + std::abs(co) < 1e-12 * n) ? 0.0 : std::atan2(s, co);
    }

  st->exp_reference.assign(joints.size(), Eigen::Vector3d::Zero());
  if (kind == EncodingKind::Continuous) {
    // The moving root: the first joint with X, Y and Z position channels and
    // three Euler rotations whose position varies (Bandai rigs keep a
    // constant joint_Root and move its child Hips); else the first such joint.
    std::vector<int> candidates;
    for (size_t jj = 0; jj < joints.size(); ++jj) {
      std::array<int, 3> axes{}, cols{};
      if (has_full_position(joints[jj]) && euler_axes(joints[jj], axes, cols)) candidates.push_back(static_cast<int>(jj));
    }
    auto moves = [&](int c) {
      const Joint& j = joints[static_cast<size_t>(c)];
      for (size_t k = 0; k < j.channels.size(); ++k)
        if (is_position(j.channels[k])) {
          auto column = data.frames.col(j.first_channel + static_cast<int>(k));
          if (column.maxCoeff() - column.minCoeff() > kConstantRange) return true;
        }
      return false;
    };
    for (int c : candidates)
      if (moves(c)) {
        st->motion_root = c;
        break;
      }
    // Descend while the joint has a single child that also moves: the Bandai
    // run and dash clips put the travel in joint_Root and the sway in Hips;
    // the body's frame is the Hips.
    while (st->motion_root >= 0) {
      int only = -1, count = 0;
      for (size_t jj = 0; jj < joints.size(); ++jj)
        if (joints[jj].parent == st->motion_root && !joints[jj].end_site) {
          only = static_cast<int>(jj);
          ++count;
        }
      if (count != 1 || std::find(candidates.begin(), candidates.end(), only) == candidates.end() || !moves(only)) break;
      st->motion_root = only;
    }
    if (st->motion_root < 0 && !candidates.empty()) st->motion_root = candidates.front();

    // The up axis: the one along which the body extends most, on average
    // over the frames (a standing, walking or climbing person is taller than
    // wide or deep).  Y on every rig in ../shared/mocap and the samples.
    WorldPose pose;
    Eigen::Vector3d extent = Eigen::Vector3d::Zero();
    std::vector<Eigen::Matrix3d> root_rot(static_cast<size_t>(n));
    for (int r = 0; r < n; ++r) {
      forward_kinematics(st->skeleton, data.frames.row(r).data(), pose);
      // Over the moving root's subtree only: a Bandai joint_Root left at the
      // origin while the body walks away would otherwise dominate.
      int top = std::max(st->motion_root, 0);
      Eigen::Vector3d lo = pose.position[static_cast<size_t>(top)], hi = lo;
      for (size_t jj = static_cast<size_t>(top); jj < joints.size(); ++jj) {
        int a = static_cast<int>(jj);
        while (a > top) a = joints[static_cast<size_t>(a)].parent;
        if (a != top) continue;
        lo = lo.cwiseMin(pose.position[jj]);
        hi = hi.cwiseMax(pose.position[jj]);
      }
      extent += hi - lo;
      if (st->motion_root >= 0) root_rot[static_cast<size_t>(r)] = pose.rotation[static_cast<size_t>(st->motion_root)];
    }
    Eigen::Index up = 1;
    extent.maxCoeff(&up);
    st->up_axis = static_cast<int>(up);

    if (st->motion_root >= 0) {
      // Heading: the ground projection of the root axis that follows the
      // root's most vertical local axis (Y up on CMU hips gives Z, the
      // facing direction; Bandai hips point X up the spine, giving Y).
      Eigen::Vector3d vertical = Eigen::Vector3d::Zero();
      for (const auto& rr : root_rot) vertical += rr.row(st->up_axis).cwiseAbs().transpose();
      Eigen::Index body_up = 0;
      vertical.maxCoeff(&body_up);
      st->heading_axis = static_cast<int>((body_up + 1) % 3);
    }

    // Each segment's exp maps start at the representative nearest the
    // joint's mean rotation, so segments agree on the branch near π.
    for (size_t jj = 0; jj < joints.size(); ++jj) {
      std::array<int, 3> axes{}, cols{};
      bool root = static_cast<int>(jj) == st->motion_root;
      if (!euler_axes(joints[jj], axes, cols)) continue;
      Eigen::Vector4d sum = Eigen::Vector4d::Zero();
      Eigen::Quaterniond first = Eigen::Quaterniond::Identity();
      for (int r = 0; r < n; ++r) {
        Eigen::Matrix3d m = root ? Eigen::Matrix3d(yaw_matrix(st->up_axis, -st->heading(root_rot[static_cast<size_t>(r)])) *
                                                   root_rot[static_cast<size_t>(r)])
                                 : st->local_rotation(static_cast<int>(jj), data.frames.row(r).data());
        Eigen::Quaterniond q(m);
        if (r == 0) first = q;
        Eigen::Vector4d c = q.coeffs();
        if (c.dot(first.coeffs()) < 0) c = -c;
        sum += c;
      }
      Eigen::Quaterniond mean;
      mean.coeffs() = sum.norm() > 1e-12 ? Eigen::Vector4d(sum.normalized()) : Eigen::Vector4d(first.coeffs());
      st->exp_reference[jj] = log_rotation(mean.toRotationMatrix());
    }
  }

  st->build_layout();
  Eigen::MatrixXd raw = st->raw_features(data);
  st->constant.assign(st->raw.size(), 0.0);
  st->kept.clear();
  for (Eigen::Index c = 0; c < raw.cols(); ++c) {
    st->constant[static_cast<size_t>(c)] = raw(0, c);
    if (raw.col(c).maxCoeff() - raw.col(c).minCoeff() >= kConstantRange) st->kept.push_back(static_cast<int>(c));
  }
  Encoding e;
  e.state_ = std::move(st);
  return e;
}

EncodingKind Encoding::kind() const { return state_->kind; }
int Encoding::feature_count() const { return static_cast<int>(state_->kept.size()); }
const Skeleton& Encoding::skeleton() const { return state_->skeleton; }
int Encoding::motion_root() const { return state_->motion_root; }
int Encoding::up_axis() const { return state_->up_axis; }

std::vector<std::string> Encoding::feature_names() const {
  std::vector<std::string> names;
  for (int k : state_->kept) names.push_back(state_->raw[static_cast<size_t>(k)].name);
  return names;
}

Eigen::MatrixXd Encoding::encode(const Dataset& data) const {
  Eigen::MatrixXd raw = state_->raw_features(data);
  Eigen::MatrixXd out(raw.rows(), feature_count());
  for (size_t k = 0; k < state_->kept.size(); ++k) out.col(static_cast<Eigen::Index>(k)) = raw.col(state_->kept[k]);
  return out;
}

RootStart Encoding::root_start(const Dataset& data, int segment) const {
  if (segment < 0 || segment >= static_cast<int>(data.segments.size()))
    fail("segment {} does not exist (the dataset has {})", segment, data.segments.size());
  RootStart start;
  int mr = state_->motion_root >= 0 ? state_->motion_root : 0;
  WorldPose pose;
  forward_kinematics(state_->skeleton, data.frames.row(data.segments[static_cast<size_t>(segment)].first_row).data(), pose);
  start.position = pose.position[static_cast<size_t>(mr)];
  if (state_->motion_root >= 0) start.heading = state_->heading(pose.rotation[static_cast<size_t>(mr)]);
  return start;
}

FrameMatrix Encoding::decode(const Eigen::MatrixXd& features, const RootStart& start) const {
  const State& st = *state_;
  if (features.cols() != feature_count())
    fail("features have {} columns but the {} encoding has {}", features.cols(), encoding_name(st.kind), feature_count());
  FrameMatrix frames = FrameMatrix::Zero(features.rows(), st.skeleton.channel_count);
  std::vector<double> raw_row = st.constant;
  std::vector<double> prev = st.channel_mean;
  Eigen::Vector3d pos = start.position;
  double psi = start.heading;
  size_t vel = 0;
  if (st.motion_root >= 0)
    while (st.raw[vel].type != FeatureType::RootHeight) ++vel;
  for (Eigen::Index r = 0; r < features.rows(); ++r) {
    for (size_t k = 0; k < st.kept.size(); ++k)
      raw_row[static_cast<size_t>(st.kept[k])] = features(r, static_cast<Eigen::Index>(k));
    st.decode_row(raw_row.data(), pos, psi, prev, frames.row(r).data());
    if (st.motion_root >= 0) {
      // Integrate the planar velocity (heading frame) and yaw rate.
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d[st.ground1()] = raw_row[vel + 1] * st.frame_time;
      d[st.ground2()] = raw_row[vel + 2] * st.frame_time;
      pos += yaw_matrix(st.up_axis, psi) * d;
      psi += raw_row[vel + 3] * st.frame_time;
    }
  }
  return frames;
}

Eigen::RowVectorXd Encoding::decode_pose(const Eigen::RowVectorXd& features) const {
  const State& st = *state_;
  if (features.size() != feature_count())
    fail("a pose has {} features but the {} encoding has {}", features.size(), encoding_name(st.kind), feature_count());
  std::vector<double> raw_row = st.constant;
  for (size_t k = 0; k < st.kept.size(); ++k) raw_row[static_cast<size_t>(st.kept[k])] = features[static_cast<Eigen::Index>(k)];
  std::vector<double> prev = st.channel_mean;
  Eigen::RowVectorXd frame = Eigen::RowVectorXd::Zero(st.skeleton.channel_count);
  st.decode_row(raw_row.data(), Eigen::Vector3d::Zero(), 0.0, prev, frame.data());
  return frame;
}

// ---------------------------------------------------------------------------
// JSON

namespace {

const nlohmann::json& field(const nlohmann::json& j, const std::string& path, const char* key) {
  if (!j.is_object()) fail("encoding JSON: '{}' must be an object", path.empty() ? "(top level)" : path);
  auto it = j.find(key);
  if (it == j.end()) fail("encoding JSON: field '{}{}' is missing", path.empty() ? "" : path + ".", key);
  return *it;
}

double number(const nlohmann::json& j, const std::string& where) {
  if (!j.is_number()) fail("encoding JSON: field '{}' must be a number", where);
  double v = j.get<double>();
  if (!std::isfinite(v)) fail("encoding JSON: field '{}' is not finite", where);
  return v;
}

int integer(const nlohmann::json& j, const std::string& where, int lo, int hi) {
  if (!j.is_number_integer()) fail("encoding JSON: field '{}' must be an integer", where);
  auto v = j.get<long long>();
  if (v < lo || v > hi) fail("encoding JSON: field '{}' = {} is outside {}..{}", where, v, lo, hi);
  return static_cast<int>(v);
}

const nlohmann::json& array(const nlohmann::json& j, const std::string& where, size_t size = SIZE_MAX) {
  if (!j.is_array()) fail("encoding JSON: field '{}' must be an array", where);
  if (size != SIZE_MAX && j.size() != size)
    fail("encoding JSON: field '{}' has {} entries, expected {}", where, j.size(), size);
  return j;
}

Eigen::Vector3d vec3(const nlohmann::json& j, const std::string& where) {
  array(j, where, 3);
  return {number(j[0], where + "[0]"), number(j[1], where + "[1]"), number(j[2], where + "[2]")};
}

Channel parse_channel(const std::string& s, const std::string& where) {
  for (int c = 0; c < 6; ++c)
    if (channel_name(static_cast<Channel>(c)) == s) return static_cast<Channel>(c);
  fail("encoding JSON: field '{}' has unknown channel '{}'", where, s);
}

}  // namespace

nlohmann::json Encoding::to_json() const {
  const State& st = *state_;
  nlohmann::json j;
  j["format"] = "posemap-encoding";
  j["version"] = 1;
  j["kind"] = encoding_name(st.kind);
  nlohmann::json sk;
  sk["position_reading"] = st.skeleton.position_reading == PositionReading::Add ? "add" : "replace";
  sk["joints"] = nlohmann::json::array();
  for (const Joint& jt : st.skeleton.joints) {
    nlohmann::json o;
    o["name"] = jt.name;
    o["parent"] = jt.parent;
    o["offset"] = {jt.offset.x(), jt.offset.y(), jt.offset.z()};
    o["channels"] = nlohmann::json::array();
    for (Channel c : jt.channels) o["channels"].push_back(std::string(channel_name(c)));
    o["end_site"] = jt.end_site;
    sk["joints"].push_back(o);
  }
  j["skeleton"] = sk;
  j["frame_time"] = st.frame_time;
  j["channel_mean"] = st.channel_mean;
  j["motion_root"] = st.motion_root;
  j["up_axis"] = st.up_axis;
  j["heading_axis"] = st.heading_axis;
  nlohmann::json refs = nlohmann::json::array();
  for (const auto& v : st.exp_reference) refs.push_back({v.x(), v.y(), v.z()});
  j["exp_reference"] = refs;
  j["kept"] = st.kept;
  j["constant"] = st.constant;
  j["feature_names"] = feature_names();  // for readers; recomputed on load
  return j;
}

Encoding Encoding::from_json(const nlohmann::json& j) {
  auto st = std::make_shared<State>();
  const nlohmann::json& fmt_field = field(j, "", "format");
  if (!fmt_field.is_string() || fmt_field.get<std::string>() != "posemap-encoding")
    fail("encoding JSON: field 'format' must be \"posemap-encoding\"");
  if (integer(field(j, "", "version"), "version", 0, 1000000) != 1)
    fail("encoding JSON: field 'version' = {} is not supported (expected 1)", field(j, "", "version").dump());
  const nlohmann::json& kind = field(j, "", "kind");
  if (!kind.is_string()) fail("encoding JSON: field 'kind' must be a string");
  try {
    st->kind = parse_encoding_name(kind.get<std::string>());
  } catch (const Error& e) {
    fail("encoding JSON: field 'kind': {}", e.what());
  }
  const nlohmann::json& sk = field(j, "", "skeleton");
  const nlohmann::json& pr = field(sk, "skeleton", "position_reading");
  if (pr == "add")
    st->skeleton.position_reading = PositionReading::Add;
  else if (pr == "replace")
    st->skeleton.position_reading = PositionReading::Replace;
  else
    fail("encoding JSON: field 'skeleton.position_reading' must be \"add\" or \"replace\"");
  const nlohmann::json& joints = array(field(sk, "skeleton", "joints"), "skeleton.joints");
  if (joints.empty()) fail("encoding JSON: field 'skeleton.joints' is empty");
  int channel = 0;
  for (size_t i = 0; i < joints.size(); ++i) {
    std::string where = fmt::format("skeleton.joints[{}]", i);
    const nlohmann::json& o = joints[i];
    Joint jt;
    const nlohmann::json& name = field(o, where, "name");
    if (!name.is_string()) fail("encoding JSON: field '{}.name' must be a string", where);
    jt.name = name.get<std::string>();
    jt.parent = integer(field(o, where, "parent"), where + ".parent", -1, static_cast<int>(i) - 1);
    if (i > 0 && jt.parent < 0) fail("encoding JSON: field '{}.parent': only joint 0 may be a root", where);
    if (i == 0 && jt.parent != -1) fail("encoding JSON: field '{}.parent' must be -1", where);
    jt.offset = vec3(field(o, where, "offset"), where + ".offset");
    const nlohmann::json& chans = array(field(o, where, "channels"), where + ".channels");
    for (size_t c = 0; c < chans.size(); ++c) {
      std::string cw = fmt::format("{}.channels[{}]", where, c);
      if (!chans[c].is_string()) fail("encoding JSON: field '{}' must be a string", cw);
      jt.channels.push_back(parse_channel(chans[c].get<std::string>(), cw));
    }
    const nlohmann::json& es = field(o, where, "end_site");
    if (!es.is_boolean()) fail("encoding JSON: field '{}.end_site' must be true or false", where);
    jt.end_site = es.get<bool>();
    if (jt.end_site && !jt.channels.empty()) fail("encoding JSON: field '{}': an End Site has no channels", where);
    jt.first_channel = channel;
    channel += static_cast<int>(jt.channels.size());
    st->skeleton.joints.push_back(std::move(jt));
  }
  st->skeleton.channel_count = channel;
  st->frame_time = number(field(j, "", "frame_time"), "frame_time");
  if (!(st->frame_time > 0.0)) fail("encoding JSON: field 'frame_time' must be positive");
  const nlohmann::json& means = array(field(j, "", "channel_mean"), "channel_mean", static_cast<size_t>(channel));
  for (size_t c = 0; c < means.size(); ++c) st->channel_mean.push_back(number(means[c], fmt::format("channel_mean[{}]", c)));
  const int nj = static_cast<int>(st->skeleton.joints.size());
  st->motion_root = integer(field(j, "", "motion_root"), "motion_root", -1, nj - 1);
  st->up_axis = integer(field(j, "", "up_axis"), "up_axis", 0, 2);
  st->heading_axis = integer(field(j, "", "heading_axis"), "heading_axis", 0, 2);
  if (st->motion_root >= 0) {
    std::array<int, 3> axes{}, cols{};
    const Joint& mr = st->skeleton.joints[static_cast<size_t>(st->motion_root)];
    if (!has_full_position(mr) || !euler_axes(mr, axes, cols))
      fail("encoding JSON: field 'motion_root': joint '{}' lacks three position and three rotation channels", mr.name);
    if (st->kind == EncodingKind::Paper) fail("encoding JSON: field 'motion_root' must be -1 for the paper encoding");
  }
  const nlohmann::json& refs = array(field(j, "", "exp_reference"), "exp_reference", static_cast<size_t>(nj));
  for (size_t i = 0; i < refs.size(); ++i) st->exp_reference.push_back(vec3(refs[i], fmt::format("exp_reference[{}]", i)));
  st->build_layout();
  const int nraw = static_cast<int>(st->raw.size());
  const nlohmann::json& cons = array(field(j, "", "constant"), "constant", st->raw.size());
  for (size_t i = 0; i < cons.size(); ++i) st->constant.push_back(number(cons[i], fmt::format("constant[{}]", i)));
  const nlohmann::json& kept = array(field(j, "", "kept"), "kept");
  for (size_t i = 0; i < kept.size(); ++i) {
    int k = integer(kept[i], fmt::format("kept[{}]", i), 0, nraw - 1);
    if (!st->kept.empty() && k <= st->kept.back()) fail("encoding JSON: field 'kept[{}]' is not ascending", i);
    st->kept.push_back(k);
  }
  Encoding e;
  e.state_ = std::move(st);
  return e;
}

}  // namespace posemap::motion
