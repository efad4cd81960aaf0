#include "motion/leg_ik.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "base/error.h"
#include "motion/encoding.h"
#include "motion/fk.h"

namespace posemap::motion {
namespace {

struct EulerJoint {
  std::array<int, 3> axes{};
  std::array<int, 3> cols{};
};

std::optional<EulerJoint> euler_joint(const Joint& j) {
  EulerJoint e;
  int n = 0;
  for (size_t c = 0; c < j.channels.size(); ++c) {
    if (!is_rotation(j.channels[c])) continue;
    if (n == 3) return std::nullopt;
    e.axes[static_cast<size_t>(n)] = channel_axis(j.channels[c]);
    e.cols[static_cast<size_t>(n)] = j.first_channel + static_cast<int>(c);
    ++n;
  }
  if (n != 3 || e.axes[0] == e.axes[1] || e.axes[1] == e.axes[2] || e.axes[0] == e.axes[2]) return std::nullopt;
  return e;
}

void set_rotation(const EulerJoint& e, const Eigen::Matrix3d& r, double* frame) {
  Eigen::Vector3d old(frame[e.cols[0]], frame[e.cols[1]], frame[e.cols[2]]);
  Eigen::Vector3d rad = matrix_to_euler(r, e.axes, old * (M_PI / 180.0)) * (180.0 / M_PI);
  for (int k = 0; k < 3; ++k) frame[e.cols[static_cast<size_t>(k)]] = rad[k];
}

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& u) {
  Eigen::Vector3d a = std::abs(u.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (a - a.dot(u) * u).normalized();
}

}  // namespace

bool two_bone_ik(const Eigen::Vector3d& hip, const Eigen::Vector3d& knee, const Eigen::Vector3d& ankle,
                 const Eigen::Vector3d& target, const Eigen::Vector3d& pole, Eigen::Vector3d& new_knee,
                 Eigen::Vector3d& new_ankle) {
  const double a = (knee - hip).norm(), b = (ankle - knee).norm();
  Eigen::Vector3d to = target - hip;
  double d = to.norm();
  Eigen::Vector3d u = d > 1e-12 ? Eigen::Vector3d(to / d) : Eigen::Vector3d((ankle - hip).normalized());
  // A reachable distance keeps the knee bent by at least 5° (no
  // straight-knee locks), unless the pose had it straighter already: the
  // hip-ankle distance at 175°, d² = a² + b² − 2ab cos 175°, or the pose's own.
  const double straight = std::sqrt(a * a + b * b - 2 * a * b * std::cos(kMaxKneeDegrees * M_PI / 180.0));
  const double lo = std::abs(a - b) + 1e-6 * (a + b),
               hi = std::min((a + b) * (1 - 1e-6), std::max(straight, (ankle - hip).norm()));
  bool reach = d >= lo && d <= hi;
  d = std::clamp(d, lo, hi);
  // Side of the knee: the current knee off the hip-target line plus a tenth
  // of the leg towards the pole, so a nearly straight knee bends towards the
  // pole instead of flipping with the sign of a tiny offset.
  Eigen::Vector3d v = (knee - hip) - (knee - hip).dot(u) * u;
  Eigen::Vector3d pp = pole - pole.dot(u) * u;
  if (pp.norm() > 1e-12) v += 0.1 * (a + b) * pp.normalized();
  v = v.norm() > 1e-12 ? Eigen::Vector3d(v.normalized()) : any_perpendicular(u);
  // Law of cosines: the angle at the hip between the thigh and the hip-ankle line.
  double cos_h = std::clamp((a * a + d * d - b * b) / (2 * a * d), -1.0, 1.0);
  new_knee = hip + a * (cos_h * u + std::sqrt(1 - cos_h * cos_h) * v);
  new_ankle = hip + d * u;
  return reach;
}

double anchor_root_to_contacts(Clip& clip, const Figure& fig, const std::vector<std::vector<bool>>& contact) {
  const int F = clip.frame_count();
  if (fig.legs.empty() || F < 2 || contact.size() != fig.legs.size()) return 0.0;
  const Skeleton& s = clip.skeleton;
  const int up = fig.up_axis;
  const Joint& root = s.joints[static_cast<size_t>(fig.root)];
  std::array<int, 3> col{-1, -1, -1};  // the root's position channel per world axis
  for (size_t c = 0; c < root.channels.size(); ++c)
    if (is_position(root.channels[c])) col[static_cast<size_t>(channel_axis(root.channels[c]))] = root.first_channel + static_cast<int>(c);
  WorldPose pose;
  std::vector<std::vector<Eigen::Vector3d>> ankle(fig.legs.size(), std::vector<Eigen::Vector3d>(static_cast<size_t>(F)));
  Eigen::Matrix3d parent = Eigen::Matrix3d::Identity();
  for (int f = 0; f < F; ++f) {
    forward_kinematics(s, clip.frames.row(f).data(), pose);
    for (size_t l = 0; l < fig.legs.size(); ++l) ankle[l][static_cast<size_t>(f)] = pose.position[static_cast<size_t>(fig.legs[l].ankle)];
    if (f == 0 && root.parent >= 0) parent = pose.rotation[static_cast<size_t>(root.parent)];
  }
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  double largest = 0.0;
  for (int f = 1; f < F; ++f) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    int n = 0;
    for (size_t l = 0; l < fig.legs.size(); ++l)
      if (contact[l][static_cast<size_t>(f)] && contact[l][static_cast<size_t>(f - 1)]) {
        d += ankle[l][static_cast<size_t>(f)] - ankle[l][static_cast<size_t>(f - 1)];
        ++n;
      }
    if (n > 0) {
      d /= n;
      d[up] = 0;
      shift -= d;
      largest = std::max(largest, shift.norm());
    }
    // Frame f and every later one carry the shift accumulated so far.
    Eigen::Vector3d local = parent.transpose() * shift;
    for (int k = 0; k < 3; ++k)
      if (col[static_cast<size_t>(k)] >= 0) clip.frames(f, col[static_cast<size_t>(k)]) += local[k];
  }
  return largest;
}

namespace {

// Outside the locks (weight < 1) the correction target − ankle changes by
// at most `rate` per frame, the blends' catch-up rate: where a short gap
// between two contacts left the blends too short to catch up the first
// lock's slide, the foot would jump (cmu_mb's walk: 17 cm in 4 frames at
// 120 fps).  A lock that begins before the foot has caught up is moved to
// where the foot is (the foot stays where the contact began), so the
// locked frames keep their exact hold.
void limit_catch_up(std::vector<Eigen::Vector3d>& target, const std::vector<Eigen::Vector3d>& ankle,
                    const std::vector<double>& weight, double rate, int up) {
  const size_t F = target.size();
  for (size_t f = 1; f < F; ++f) {
    if (weight[f] >= 1.0) continue;
    const Eigen::Vector3d prev = target[f - 1] - ankle[f - 1];
    const Eigen::Vector3d d = target[f] - ankle[f] - prev;
    if (d.norm() > rate) target[f] = ankle[f] + prev + d * (rate / d.norm());
    if (f + 1 >= F || weight[f + 1] < 1.0) continue;
    // The next frame starts a lock: move it (and its blend out) by what the
    // limit leaves between the foot and the lock.
    const Eigen::Vector3d prev2 = target[f] - ankle[f];
    Eigen::Vector3d want = target[f + 1] - ankle[f + 1] - prev2;
    if (want.norm() <= rate) continue;
    Eigen::Vector3d shift = -(want - want * (rate / want.norm()));
    shift[up] = 0;
    size_t g = f + 1;
    for (; g < F && weight[g] >= 1.0; ++g) target[g] += shift;
    for (; g < F && weight[g] > 0.0; ++g) target[g] += weight[g] * shift;
  }
}

// The runs of contact, split between two pinned frames that one run holds
// (each part then keeps its own pinned frame's foot position).
std::vector<std::pair<int, int>> contact_runs(const std::vector<bool>& c, const std::vector<int>& pins) {
  const int F = static_cast<int>(c.size());
  std::vector<std::pair<int, int>> runs;
  for (int f = 0; f < F; ++f) {
    if (!c[static_cast<size_t>(f)] || (f > 0 && c[static_cast<size_t>(f - 1)])) continue;
    int e = f;
    while (e + 1 < F && c[static_cast<size_t>(e + 1)]) ++e;
    int start = f;
    auto p = std::lower_bound(pins.begin(), pins.end(), f);
    for (; p != pins.end() && std::next(p) != pins.end() && *std::next(p) <= e; ++p) {
      const int mid = (*p + *std::next(p)) / 2;
      runs.push_back({start, mid});
      start = mid + 1;
    }
    runs.push_back({start, e});
  }
  return runs;
}

// Pinned frames keep their pose: the correction target − ankle is zero
// there and grows by at most `rate` per frame away from them.
void fade_at_pins(std::vector<Eigen::Vector3d>& target, const std::vector<Eigen::Vector3d>& ankle,
                  const std::vector<int>& pins, double rate) {
  if (pins.empty()) return;
  const int F = static_cast<int>(target.size());
  size_t next = 0;
  for (int f = 0; f < F; ++f) {
    while (next < pins.size() && pins[next] < f) ++next;
    int d = F;
    if (next < pins.size()) d = pins[next] - f;
    if (next > 0) d = std::min(d, f - pins[next - 1]);
    const Eigen::Vector3d corr = target[static_cast<size_t>(f)] - ankle[static_cast<size_t>(f)];
    const double cap = rate * d;
    if (corr.norm() > cap) target[static_cast<size_t>(f)] = ankle[static_cast<size_t>(f)] + corr * (cap / corr.norm());
  }
}

// The ankles' targets: per leg, the locks (intervals of contact) with blends
// whose length lets the foot catch up at no more than one leg length per
// second; `locked_frames` counts the leg-frames held fully.
std::vector<std::vector<Eigen::Vector3d>> lock_targets(const std::vector<std::vector<Eigen::Vector3d>>& ankle,
                                                       const std::vector<std::vector<bool>>& contact, const Figure& fig,
                                                       double dt, const FootLockOptions& o, int& locked_frames) {
  const size_t L = fig.legs.size();
  const int F = ankle.empty() ? 0 : static_cast<int>(ankle[0].size());
  const int up = fig.up_axis;
  const int kmin = std::max(1, static_cast<int>(std::lround(o.blend_seconds / dt)));
  std::vector<std::vector<Eigen::Vector3d>> target = ankle;
  std::vector<int> pins;
  for (int p : o.pinned)
    if (p >= 0 && p < F) pins.push_back(p);
  std::sort(pins.begin(), pins.end());
  pins.erase(std::unique(pins.begin(), pins.end()), pins.end());
  for (size_t l = 0; l < L; ++l) {
    const std::vector<std::pair<int, int>> runs = contact_runs(contact[l], pins);
    std::vector<double> weight(static_cast<size_t>(F), 0.0);
    for (size_t r = 0; r < runs.size(); ++r) {
      auto [a, b] = runs[r];
      // A lock across a pinned frame holds the foot where that frame has it.
      auto pin = std::lower_bound(pins.begin(), pins.end(), a);
      Eigen::Vector3d lock = ankle[l][static_cast<size_t>(pin != pins.end() && *pin <= b ? *pin : a)];
      int gap_before = r > 0 ? (a - runs[r - 1].second) / 2 : a;
      int gap_after = r + 1 < runs.size() ? (runs[r + 1].first - b) / 2 : F - 1 - b;
      auto catch_up = [&](int f) {
        Eigen::Vector3d d = ankle[l][static_cast<size_t>(f)] - lock;
        d[up] = 0;
        return std::max(kmin, static_cast<int>(std::ceil(d.norm() / (fig.leg_length * dt))));
      };
      int kin = std::min(catch_up(std::max(a - kmin, 0)), gap_before);
      int kout = std::min(catch_up(std::min(b + kmin, F - 1)), gap_after);
      for (int f = std::max(0, a - kin); f <= std::min(F - 1, b + kout); ++f) {
        double w = f < a ? smoothstep(1.0 - static_cast<double>(a - f) / (kin + 1))
                 : f > b ? smoothstep(1.0 - static_cast<double>(f - b) / (kout + 1))
                         : 1.0;
        if (w <= weight[static_cast<size_t>(f)]) continue;
        weight[static_cast<size_t>(f)] = w;
        Eigen::Vector3d t = ankle[l][static_cast<size_t>(f)];
        for (int k = 0; k < 3; ++k)
          if (k != up) t[k] = (1 - w) * t[k] + w * lock[k];
        target[l][static_cast<size_t>(f)] = t;
        if (w >= 1.0) ++locked_frames;
      }
    }
    limit_catch_up(target[l], ankle[l], weight, fig.leg_length * dt, up);
    fade_at_pins(target[l], ankle[l], pins, fig.leg_length * dt);
  }
  return target;
}

// Each knee's usual bend direction in the root's frame: its offsets from the
// hip-ankle line over the clip, summed (the more bent, the more weight).
std::vector<Eigen::Vector3d> usual_knee_bends(const Clip& clip, const Figure& fig) {
  const Skeleton& s = clip.skeleton;
  const int F = clip.frame_count();
  const size_t L = fig.legs.size();
  WorldPose pose;
  std::vector<Eigen::Vector3d> usual(L, Eigen::Vector3d::Zero());
  for (int f = 0; f < F; ++f) {
    forward_kinematics(s, clip.frames.row(f).data(), pose);
    for (size_t l = 0; l < L; ++l) {
      const auto H = static_cast<size_t>(fig.legs[l].hip), K = static_cast<size_t>(fig.legs[l].knee),
                 A = static_cast<size_t>(fig.legs[l].ankle);
      Eigen::Vector3d line = (pose.position[A] - pose.position[H]).normalized();
      Eigen::Vector3d side = (pose.position[K] - pose.position[H]) - (pose.position[K] - pose.position[H]).dot(line) * line;
      usual[l] += pose.rotation[static_cast<size_t>(fig.root)].transpose() * side;
    }
  }
  for (auto& u : usual) u = u.norm() > 1e-12 ? Eigen::Vector3d(u.normalized()) : Eigen::Vector3d::Zero();
  return usual;
}

}  // namespace

FootLockReport apply_foot_lock(Clip& clip, const Figure& fig, double floor,
                               const std::vector<std::vector<bool>>& contact, const FootLockOptions& o) {
  FootLockReport rep;
  const int F = clip.frame_count();
  rep.frame_change.assign(static_cast<size_t>(F), 0.0);
  if (fig.legs.empty() || F == 0 || (!o.lock && !o.clamp)) return rep;
  const Skeleton& s = clip.skeleton;
  const int up = fig.up_axis;
  const size_t L = fig.legs.size();
  std::vector<std::array<EulerJoint, 3>> ej(L);
  for (size_t l = 0; l < L; ++l) {
    const LegChain& leg = fig.legs[l];
    std::array<int, 3> js{leg.hip, leg.knee, leg.ankle};
    for (int k = 0; k < 3; ++k) {
      auto e = euler_joint(s.joints[static_cast<size_t>(js[static_cast<size_t>(k)])]);
      if (!e) fail("foot lock: joint '{}' lacks three rotation channels", s.joints[static_cast<size_t>(js[static_cast<size_t>(k)])].name);
      ej[l][static_cast<size_t>(k)] = *e;
    }
  }
  // Pass 1: where the ankles are, and how far each foot's lowest point sits
  // below its ankle (the foot keeps its world orientation, so this stays).
  std::vector<std::vector<Eigen::Vector3d>> ankle(L, std::vector<Eigen::Vector3d>(static_cast<size_t>(F)));
  std::vector<std::vector<double>> below(L, std::vector<double>(static_cast<size_t>(F)));
  std::vector<std::vector<Eigen::Vector3d>> before(static_cast<size_t>(F));
  WorldPose pose;
  for (int f = 0; f < F; ++f) {
    forward_kinematics(s, clip.frames.row(f).data(), pose);
    before[static_cast<size_t>(f)] = pose.position;
    for (size_t l = 0; l < L; ++l) {
      Eigen::Vector3d p = pose.position[static_cast<size_t>(fig.legs[l].ankle)];
      ankle[l][static_cast<size_t>(f)] = p;
      double low = p[up];
      for (int j : fig.legs[l].foot) low = std::min(low, pose.position[static_cast<size_t>(j)][up]);
      below[l][static_cast<size_t>(f)] = p[up] - low;
    }
  }
  // Targets: per leg, the locks (intervals of contact) with blends.
  const std::vector<std::vector<Eigen::Vector3d>> target =
      o.lock ? lock_targets(ankle, contact, fig, clip.frame_time, o, rep.locked_frames) : ankle;
  // Pass 2: IK per frame and leg, then lift the root by what is left below
  // the floor.
  int root_up_col = -1;
  {
    const Joint& r = s.joints[static_cast<size_t>(fig.root)];
    for (size_t c = 0; c < r.channels.size(); ++c)
      if (is_position(r.channels[c]) && channel_axis(r.channels[c]) == up) root_up_col = r.first_channel + static_cast<int>(c);
  }
  std::vector<Eigen::Vector3d> pole(L, Eigen::Vector3d::Zero());
  const std::vector<Eigen::Vector3d> usual = usual_knee_bends(clip, fig);
  std::vector<bool> pinned(static_cast<size_t>(F), false);
  for (int p : o.pinned)
    if (p >= 0 && p < F) pinned[static_cast<size_t>(p)] = true;
  for (int f = 0; f < F; ++f) {
    if (pinned[static_cast<size_t>(f)]) continue;
    double* frame = clip.frames.row(f).data();
    forward_kinematics(s, frame, pose);
    bool changed = false;
    const bool clamp_here =
        o.clamp && (o.clamp_frames.empty() || (static_cast<size_t>(f) < o.clamp_frames.size() && o.clamp_frames[static_cast<size_t>(f)]));
    for (size_t l = 0; l < L; ++l) {
      const LegChain& leg = fig.legs[l];
      Eigen::Vector3d t = target[l][static_cast<size_t>(f)];
      if (clamp_here) t[up] = std::max(t[up], floor + below[l][static_cast<size_t>(f)]);
      const auto H = static_cast<size_t>(leg.hip), K = static_cast<size_t>(leg.knee), A = static_cast<size_t>(leg.ankle);
      if ((t - pose.position[A]).norm() < 1e-9 * fig.leg_length) continue;
      Eigen::Vector3d knee, ank;
      Eigen::Vector3d side = (pose.position[K] - pose.position[H]) -
                             (pose.position[K] - pose.position[H]).dot((pose.position[A] - pose.position[H]).normalized()) *
                                 (pose.position[A] - pose.position[H]).normalized();
      // The pole: this knee's own bend where it is clearly bent, else the
      // leg's usual bend direction in the root's frame.
      pole[l] = side.norm() > 0.1 * fig.leg_length ? Eigen::Vector3d(side.normalized())
                                                   : Eigen::Vector3d(pose.rotation[static_cast<size_t>(fig.root)] * usual[l]);
      if (!two_bone_ik(pose.position[H], pose.position[K], pose.position[A], t, pole[l], knee, ank)) ++rep.unreachable;
      // Hip: turn the thigh onto the new knee; knee: the shin onto the new
      // ankle; ankle: its old world orientation.
      Eigen::Matrix3d hip_w = pose.rotation[H], knee_w = pose.rotation[K], ankle_w = pose.rotation[A];
      Eigen::Matrix3d qh = Eigen::Quaterniond::FromTwoVectors(pose.position[K] - pose.position[H], knee - pose.position[H])
                               .toRotationMatrix();
      Eigen::Matrix3d hip_new = qh * hip_w;
      Eigen::Matrix3d knee_mid = qh * knee_w;
      Eigen::Vector3d shin = qh * (pose.position[A] - pose.position[K]);
      Eigen::Matrix3d qk = Eigen::Quaterniond::FromTwoVectors(shin, ank - knee).toRotationMatrix();
      Eigen::Matrix3d knee_new = qk * knee_mid;
      int hp = s.joints[H].parent;
      Eigen::Matrix3d parent_w = hp >= 0 ? pose.rotation[static_cast<size_t>(hp)] : Eigen::Matrix3d::Identity();
      set_rotation(ej[l][0], parent_w.transpose() * hip_new, frame);
      // The knee's parent is the hip (analyse_figure); the ankle's the knee.
      set_rotation(ej[l][1], hip_new.transpose() * knee_new, frame);
      set_rotation(ej[l][2], knee_new.transpose() * ankle_w, frame);
      changed = true;
    }
    if (clamp_here) {
      if (changed) forward_kinematics(s, frame, pose);
      const double low = lowest_foot_point(pose.position, fig);
      if (low < floor && root_up_col >= 0) {
        frame[root_up_col] += floor - low;
        rep.root_lift_max = std::max(rep.root_lift_max, floor - low);
        changed = true;
      }
    }
    if (changed) {
      forward_kinematics(s, frame, pose);
      double m = 0;
      for (size_t j = 0; j < pose.position.size(); ++j)
        m = std::max(m, (pose.position[j] - before[static_cast<size_t>(f)][j]).norm());
      rep.frame_change[static_cast<size_t>(f)] = m;
    }
  }
  return rep;
}

}  // namespace posemap::motion
