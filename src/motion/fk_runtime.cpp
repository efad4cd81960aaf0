#include "motion/fk_runtime.h"

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>

namespace posemap::motion {

namespace {

// r ← r · R_axis(a), applied in place to the two columns it mixes (no 3×3
// product): X mixes columns (1, 2), Y (2, 0), Z (0, 1).
void right_rotate(Eigen::Matrix3d& r, int axis, double a) {
  if (a == 0.0) return;  // exactly the identity (cos 0 = 1, sin 0 = 0): constant and exp-map-set channels
  const double c = std::cos(a), s = std::sin(a);
  int i = 1, k = 2;
  if (axis == 1) {
    i = 2;
    k = 0;
  } else if (axis == 2) {
    i = 0;
    k = 1;
  }
  const Eigen::Vector3d ci = r.col(i), ck = r.col(k);
  r.col(i) = c * ci + s * ck;
  r.col(k) = c * ck - s * ci;
}

}  // namespace

int pelvis_joint(const Skeleton& skeleton) {
  int j = skeleton.root();
  for (int child = skeleton.only_child(j); child >= 0; child = skeleton.only_child(j)) j = child;
  return j;
}

CompiledSkeleton::CompiledSkeleton(const Skeleton& s) {
  replace_ = s.position_reading == PositionReading::Replace;
  pelvis_ = s.joints.empty() ? 0 : pelvis_joint(s);
  joints_.reserve(s.joints.size());
  for (const Joint& joint : s.joints) {
    J j{};
    j.parent = joint.parent;
    j.end_site = joint.end_site;
    j.offset = joint.offset;
    j.pos_col[0] = j.pos_col[1] = j.pos_col[2] = -1;
    j.rot_count = 0;
    for (size_t c = 0; c < joint.channels.size() && c < 6; ++c) {
      const Channel ch = joint.channels[c];
      const int col = joint.first_channel + static_cast<int>(c);
      if (is_position(ch)) {
        j.pos_col[channel_axis(ch)] = col;
      } else {
        j.rot_axis[j.rot_count] = channel_axis(ch);
        j.rot_col[j.rot_count] = col;
        ++j.rot_count;
      }
    }
    joints_.push_back(j);
  }
}

void CompiledSkeleton::world(const double* frame, std::vector<Eigen::Vector3d>& pos,
                             std::vector<Eigen::Matrix3d>& rot) const {
  constexpr double kDeg = std::numbers::pi / 180.0;
  const size_t n = joints_.size();
  pos.resize(n);
  rot.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const J& j = joints_[k];
    const Eigen::Vector3d t = translation(j, frame);
    Eigen::Matrix3d& r = rot[k];
    if (j.parent < 0) {
      pos[k] = t;
      r.setIdentity();
    } else {
      const auto p = static_cast<size_t>(j.parent);
      pos[k] = pos[p] + rot[p] * t;
      r = rot[p];
    }
    if (!j.end_site)
      for (int c = 0; c < j.rot_count; ++c) right_rotate(r, j.rot_axis[c], frame[j.rot_col[c]] * kDeg);
  }
}

Eigen::Vector3d CompiledSkeleton::translation(const J& j, const double* frame) const {
  Eigen::Vector3d t = j.offset;
  // Add reading: OFFSET + channel; Replace: the channel stands for the
  // OFFSET on its axis (an axis without a channel keeps its OFFSET).
  for (int a = 0; a < 3; ++a) {
    if (j.pos_col[a] < 0) continue;
    if (replace_) t[a] = frame[j.pos_col[a]];
    else t[a] += frame[j.pos_col[a]];
  }
  return t;
}

void CompiledSkeleton::local(const double* frame, LocalPose& out) const {
  constexpr double kDeg = std::numbers::pi / 180.0;
  const size_t n = joints_.size();
  out.translation.resize(n);
  out.rotation.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const J& j = joints_[k];
    out.translation[k] = translation(j, frame);
    Eigen::Matrix3d& r = out.rotation[k];
    r.setIdentity();
    if (!j.end_site)
      for (int c = 0; c < j.rot_count; ++c) right_rotate(r, j.rot_axis[c], frame[j.rot_col[c]] * kDeg);
  }
}

void CompiledSkeleton::world(const LocalPose& local, std::vector<Eigen::Vector3d>& pos,
                             std::vector<Eigen::Matrix3d>& rot) const {
  const size_t n = joints_.size();
  pos.resize(n);
  rot.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const int parent = joints_[k].parent;
    if (parent < 0) {
      pos[k] = local.translation[k];
      rot[k] = local.rotation[k];
    } else {
      const auto p = static_cast<size_t>(parent);
      pos[k] = pos[p] + rot[p] * local.translation[k];
      // An End Site's local rotation is the identity (local()), so its
      // parent's orientation, without the product.
      if (joints_[k].end_site) rot[k] = rot[p];
      else rot[k].noalias() = rot[p] * local.rotation[k];
    }
  }
}

Eigen::Matrix3d CompiledSkeleton::heading_undo(const Eigen::Matrix3d& pelvis_rotation, bool keep_heading) {
  if (keep_heading) return Eigen::Matrix3d::Identity();
  // Heading = the twist of the pelvis rotation about the vertical axis
  // (swing-twist split): continuous, and exactly θ more after Ry(θ)·R.
  // With θ = 2 atan2(y, w) from the quaternion (w, x, y, z), cos θ and
  // sin θ follow from the half angle without trigonometry:
  // cos θ = (w² − y²)/(w² + y²), sin θ = 2wy/(w² + y²).  Ry(−θ) then has
  // c = cos θ, s = −sin θ.  (w, y) = 0 (the pelvis upside down, no twist
  // defined) keeps θ = 0.
  const Eigen::Quaterniond q(pelvis_rotation);
  const double w = q.w(), y = q.y(), n = w * w + y * y;
  const double c = n > 0 ? (w * w - y * y) / n : 1.0, s = n > 0 ? -2.0 * w * y / n : 0.0;
  Eigen::Matrix3d m;
  m << c, 0, s, 0, 1, 0, -s, 0, c;
  return m;
}

void CompiledSkeleton::normalized_rows(const FrameMatrix& frames, Eigen::Index r0, Eigen::Index r1,
                                       bool keep_heading, Eigen::MatrixXd& out) const {
  std::vector<Eigen::Vector3d> position;
  std::vector<Eigen::Matrix3d> rotation;
  for (Eigen::Index r = r0; r < r1; ++r)
    normalized(frames.row(r).data(), keep_heading, position, rotation, [&](int k, const Eigen::Vector3d& p) {
      for (int a = 0; a < 3; ++a) out(r, 3 * k + a) = p(a);
    });
}

namespace {
template <typename Mat>
PositionRanges ranges_of(const Mat& pos) {
  const Eigen::Index J = pos.cols() / 3, n = pos.rows();
  PositionRanges r;
  r.lo.assign(static_cast<size_t>(J), Eigen::Vector3d::Zero());
  r.hi = r.lo;
  r.max_norm.assign(static_cast<size_t>(J), 0.0);
  if (n == 0) return r;
  for (Eigen::Index k = 0; k < J; ++k) {
    const auto u = static_cast<size_t>(k);
    for (int a = 0; a < 3; ++a) {
      r.lo[u](a) = static_cast<double>(pos.col(3 * k + a).minCoeff());
      r.hi[u](a) = static_cast<double>(pos.col(3 * k + a).maxCoeff());
    }
    r.max_norm[u] = std::sqrt(static_cast<double>((pos.col(3 * k).array().square() + pos.col(3 * k + 1).array().square() +
                               pos.col(3 * k + 2).array().square()).maxCoeff()));
  }
  return r;
}
}  // namespace

PositionRanges position_ranges(const Eigen::MatrixXd& pos) { return ranges_of(pos); }
PositionRanges position_ranges(const Eigen::MatrixXf& pos) { return ranges_of(pos); }

Eigen::MatrixX3d normalized_positions(const Skeleton& skeleton, const double* channels, bool keep_heading) {
  const CompiledSkeleton fk(skeleton);
  Eigen::MatrixX3d out(fk.joint_count(), 3);
  std::vector<Eigen::Vector3d> pos;
  std::vector<Eigen::Matrix3d> rot;
  fk.normalized(channels, keep_heading, pos, rot, [&](int k, const Eigen::Vector3d& p) { out.row(k) = p.transpose(); });
  return out;
}

}  // namespace posemap::motion
