#include "motion/encoding.h"
#include "motion/encoding_state.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "base/error.h"
#include "motion/fk.h"
#include "motion/fk_runtime.h"

namespace posemap::motion {

std::string encoding_name(EncodingKind kind) { return kind == EncodingKind::Paper ? "paper" : "continuous"; }

EncodingKind parse_encoding_name(const std::string& name) {
  if (name == "paper") return EncodingKind::Paper;
  if (name == "continuous") return EncodingKind::Continuous;
  fail("unknown encoding '{}' (expected 'paper' or 'continuous')", name);
}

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

void Encoding::State::fit_channel_means(const Dataset& data) {
  const int n = data.rows();
  const auto& joints = skeleton.joints;
  channel_mean.assign(static_cast<size_t>(data.skeleton.channel_count), 0.0);
  for (const Joint& j : joints)
    for (size_t c = 0; c < j.channels.size(); ++c) {
      if (!is_rotation(j.channels[c])) continue;
      int col = j.first_channel + static_cast<int>(c);
      double s = 0.0, co = 0.0;
      for (int r = 0; r < n; ++r) {
        s += std::sin(data.frames(r, col) * kDeg);
        co += std::cos(data.frames(r, col) * kDeg);
      }
      channel_mean[static_cast<size_t>(col)] = (std::abs(s) + std::abs(co) < 1e-12 * n) ? 0.0 : std::atan2(s, co);
    }
}

void Encoding::State::fit_continuous(const Dataset& data) {
  const int n = data.rows();
  const auto& joints = skeleton.joints;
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
      motion_root = c;
      break;
    }
  // Descend while the joint has a single child that also moves: the Bandai
  // run and dash clips put the travel in joint_Root and the sway in Hips;
  // the body's frame is the Hips.
  while (motion_root >= 0) {
    const int only = skeleton.only_child(motion_root);
    if (only < 0 || std::find(candidates.begin(), candidates.end(), only) == candidates.end() || !moves(only)) break;
    motion_root = only;
  }
  if (motion_root < 0 && !candidates.empty()) motion_root = candidates.front();

  // The up axis: the one along which the body extends most, on average
  // over the frames (a standing, walking or climbing person is taller than
  // wide or deep).  Y on every rig in ../shared/mocap and the samples.
  WorldPose pose;
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();
  std::vector<Eigen::Matrix3d> root_rot(static_cast<size_t>(n));
  for (int r = 0; r < n; ++r) {
    forward_kinematics(skeleton, data.frames.row(r).data(), pose);
    // Over the moving root's subtree only: a Bandai joint_Root left at the
    // origin while the body walks away would otherwise dominate.
    int top = std::max(motion_root, 0);
    Eigen::Vector3d lo = pose.position[static_cast<size_t>(top)], hi = lo;
    for (size_t jj = static_cast<size_t>(top); jj < joints.size(); ++jj) {
      int a = static_cast<int>(jj);
      while (a > top) a = joints[static_cast<size_t>(a)].parent;
      if (a != top) continue;
      lo = lo.cwiseMin(pose.position[jj]);
      hi = hi.cwiseMax(pose.position[jj]);
    }
    extent += hi - lo;
    if (motion_root >= 0) root_rot[static_cast<size_t>(r)] = pose.rotation[static_cast<size_t>(motion_root)];
  }
  Eigen::Index up = 1;
  extent.maxCoeff(&up);
  up_axis = static_cast<int>(up);

  if (motion_root >= 0) {
    // Heading: the ground projection of the root axis that follows the
    // root's most vertical local axis (Y up on CMU hips gives Z, the
    // facing direction; Bandai hips point X up the spine, giving Y).
    Eigen::Vector3d vertical = Eigen::Vector3d::Zero();
    for (const auto& rr : root_rot) vertical += rr.row(up_axis).cwiseAbs().transpose();
    Eigen::Index body_up = 0;
    vertical.maxCoeff(&body_up);
    heading_axis = static_cast<int>((body_up + 1) % 3);
  }

  // Each segment's exp maps start at the representative nearest the
  // joint's mean rotation, so segments agree on the branch near π.
  for (size_t jj = 0; jj < joints.size(); ++jj) {
    std::array<int, 3> axes{}, cols{};
    bool root = static_cast<int>(jj) == motion_root;
    if (!euler_axes(joints[jj], axes, cols)) continue;
    Eigen::Vector4d sum = Eigen::Vector4d::Zero();
    Eigen::Quaterniond first = Eigen::Quaterniond::Identity();
    for (int r = 0; r < n; ++r) {
      Eigen::Matrix3d m = root ? Eigen::Matrix3d(yaw_matrix(up_axis, -heading(root_rot[static_cast<size_t>(r)])) *
                                                 root_rot[static_cast<size_t>(r)])
                               : local_rotation(static_cast<int>(jj), data.frames.row(r).data());
      Eigen::Quaterniond q(m);
      if (r == 0) first = q;
      Eigen::Vector4d c = q.coeffs();
      if (c.dot(first.coeffs()) < 0) c = -c;
      sum += c;
    }
    Eigen::Quaterniond mean;
    mean.coeffs() = sum.norm() > 1e-12 ? Eigen::Vector4d(sum.normalized()) : Eigen::Vector4d(first.coeffs());
    exp_reference[jj] = log_rotation(mean.toRotationMatrix());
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
  const auto& joints = st->skeleton.joints;

  st->fit_channel_means(data);
  st->exp_reference.assign(joints.size(), Eigen::Vector3d::Zero());
  if (kind == EncodingKind::Continuous) st->fit_continuous(data);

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

void Encoding::decode_pose_local(const Eigen::Ref<const Eigen::RowVectorXd>& features, const CompiledSkeleton& fk,
                                 LocalPose& out) const {
  const State& st = *state_;
  if (features.size() != feature_count())
    fail("a pose has {} features but the {} encoding has {}", features.size(), encoding_name(st.kind), feature_count());
  if (fk.joint_count() != static_cast<int>(st.skeleton.joints.size()))
    fail("internal: FK compiled for {} joints, the encoding's skeleton has {}", fk.joint_count(),
         st.skeleton.joints.size());
  if (st.kind == EncodingKind::Paper) {
    fk.local(decode_pose(features).data(), out);
    return;
  }
  // Scratch kept per thread: the maps decode every cell of a grid here.
  thread_local std::vector<double> raw_row;
  thread_local std::vector<double> frame;
  thread_local std::vector<int> chain;
  raw_row = st.constant;
  for (size_t k = 0; k < st.kept.size(); ++k) raw_row[static_cast<size_t>(st.kept[k])] = features[static_cast<Eigen::Index>(k)];
  // Position and angle features as channels (exp-map joints' rotation
  // channels stay 0: their rotation is set below).
  frame.assign(static_cast<size_t>(st.skeleton.channel_count), 0.0);
  for (int fi : st.channel_features) {
    const RawFeature& f = st.raw[static_cast<size_t>(fi)];
    const double v = raw_row[static_cast<size_t>(fi)];
    frame[static_cast<size_t>(f.column)] = f.type == FeatureType::Angle ? v / kDeg : v;
  }
  fk.local(frame.data(), out);
  // The exp-map joints' rotations, all at once (exp_rotations).
  thread_local std::vector<double> exp_v;
  thread_local std::vector<Eigen::Matrix3d> exp_r;
  exp_v.clear();
  for (int fi : st.exp_features)
    exp_v.insert(exp_v.end(), raw_row.begin() + fi, raw_row.begin() + fi + 3);
  exp_r.resize(st.exp_features.size());
  exp_rotations(exp_v.data(), static_cast<int>(st.exp_features.size()), exp_r.data());
  for (size_t e = 0; e < st.exp_features.size(); ++e)
    out.rotation[static_cast<size_t>(st.raw[static_cast<size_t>(st.exp_features[e])].joint)] = exp_r[e];
  if (st.motion_root < 0) return;
  // The moving root as decode_row puts it (ground origin, zero heading),
  // relative to its parent's world transform from the local ones above.
  const auto& joints = st.skeleton.joints;
  const auto base = static_cast<size_t>(st.root_height_feature);
  Eigen::Vector3d world_pos = Eigen::Vector3d::Zero();
  world_pos[st.up_axis] = raw_row[base];
  const Eigen::Matrix3d world_rot = exp_rotation(Eigen::Vector3d(raw_row[base + 4], raw_row[base + 5], raw_row[base + 6]));
  chain.clear();
  for (int p = joints[static_cast<size_t>(st.motion_root)].parent; p >= 0; p = joints[static_cast<size_t>(p)].parent)
    chain.push_back(p);
  Eigen::Matrix3d parent_rot = Eigen::Matrix3d::Identity();
  Eigen::Vector3d parent_pos = Eigen::Vector3d::Zero();
  for (auto c = chain.rbegin(); c != chain.rend(); ++c) {
    parent_pos += parent_rot * out.translation[static_cast<size_t>(*c)];
    parent_rot = parent_rot * out.rotation[static_cast<size_t>(*c)];
  }
  const auto r = static_cast<size_t>(st.motion_root);
  // The moving root has all three position channels (has_full_position), so
  // under either reading its translation is the decoded one.
  out.translation[r] = parent_rot.transpose() * (world_pos - parent_pos);
  out.rotation[r] = parent_rot.transpose() * world_rot;
}

}  // namespace posemap::motion
