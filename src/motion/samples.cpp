#include "motion/samples.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>

#include "motion/bvh.h"
#include "motion/encoding.h"
#include "motion/fk.h"

namespace posemap::motion {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr double kFrameTime = 1.0 / 30.0;

double clamp01(double x) { return std::clamp(x, 0.0, 1.0); }
double smooth(double x) {
  x = clamp01(x);
  return x * x * (3.0 - 2.0 * x);
}
double lerp(double a, double b, double t) { return a + (b - a) * t; }
Eigen::Vector3d lerp(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t) { return a + (b - a) * t; }
// 0 before a, 1 after b, smooth between.
double ramp(double t, double a, double b) { return smooth((t - a) / (b - a)); }
// A smooth bump: 0 at a and b, 1 half way.
double bump(double t, double a, double b) {
  double u = clamp01((t - a) / (b - a));
  return std::sin(kPi * u);
}

Eigen::Matrix3d rx(double deg) { return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix(); }
Eigen::Matrix3d ry(double deg) { return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d rz(double deg) { return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
// Local rotations are written as yaw · pitch · roll about Y, X, Z (then
// re-expressed in the channels' ZXY order).
Eigen::Matrix3d rot(double pitch_x, double yaw_y = 0.0, double roll_z = 0.0) { return ry(yaw_y) * rx(pitch_x) * rz(roll_z); }

struct Rig {
  Skeleton skeleton;
  int hips, chest, neck, head;
  int collar[2], uparm[2], lowarm[2], hand[2];  // [0] left, [1] right
  int upleg[2], lowleg[2], foot[2];
};

void add_joint(Skeleton& s, const std::string& name, int parent, Eigen::Vector3d offset, bool end_site = false) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.end_site = end_site;
  j.first_channel = s.channel_count;
  if (!end_site) {
    if (parent < 0)
      j.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation, Channel::Xrotation,
                    Channel::Yrotation};
    else
      j.channels = {Channel::Zrotation, Channel::Xrotation, Channel::Yrotation};
  }
  s.channel_count += static_cast<int>(j.channels.size());
  s.joints.push_back(j);
}

// Depth-first like misc/sprint.bvh: spine and arms, then legs.  Proportions of
// a 1.75 m adult in centimetres; left is +X, forward +Z.
Skeleton build_skeleton() {
  Skeleton s;
  auto last = [&] { return static_cast<int>(s.joints.size()) - 1; };
  add_joint(s, "Hips", -1, {0, 0, 0});
  add_joint(s, "Chest", 0, {0, 14, -1});
  int chest = last();
  add_joint(s, "Neck", chest, {0, 32, 0});
  add_joint(s, "Head", last(), {0, 9, 2});
  add_joint(s, "Head_end", last(), {0, 17, 1}, true);
  for (int side = 0; side < 2; ++side) {
    double m = side == 0 ? 1.0 : -1.0;
    std::string p = side == 0 ? "Left" : "Right";
    add_joint(s, p + "Collar", chest, {3 * m, 28, 1});
    add_joint(s, p + "UpArm", last(), {14 * m, 2, -2});
    add_joint(s, p + "LowArm", last(), {0, -29, 0});
    add_joint(s, p + "Hand", last(), {0, -26, 0});
    add_joint(s, p + "Hand_end", last(), {0, -17, 1}, true);
  }
  for (int side = 0; side < 2; ++side) {
    double m = side == 0 ? 1.0 : -1.0;
    std::string p = side == 0 ? "Left" : "Right";
    add_joint(s, p + "UpLeg", 0, {9 * m, -4, 0});
    add_joint(s, p + "LowLeg", last(), {0, -44, 1});
    add_joint(s, p + "Foot", last(), {0, -43, -1});
    add_joint(s, p + "Foot_end", last(), {0, -8, 13}, true);
  }
  return s;
}

Rig make_rig() {
  Rig r;
  r.skeleton = build_skeleton();
  auto f = [&](const char* n) { return r.skeleton.find(n); };
  r.hips = f("Hips");
  r.chest = f("Chest");
  r.neck = f("Neck");
  r.head = f("Head");
  const char* sides[2] = {"Left", "Right"};
  for (int s = 0; s < 2; ++s) {
    std::string p = sides[s];
    r.collar[s] = f((p + "Collar").c_str());
    r.uparm[s] = f((p + "UpArm").c_str());
    r.lowarm[s] = f((p + "LowArm").c_str());
    r.hand[s] = f((p + "Hand").c_str());
    r.upleg[s] = f((p + "UpLeg").c_str());
    r.lowleg[s] = f((p + "LowLeg").c_str());
    r.foot[s] = f((p + "Foot").c_str());
  }
  return r;
}

// Ankle height above the sole, and the heel and ball contact points relative
// to the ankle with the foot flat.
constexpr double kAnkle = 8.0;
const Eigen::Vector3d kHeel(0, -kAnkle, -5);
const Eigen::Vector3d kBall(0, -kAnkle, 12);

// Builds one frame from world-space wishes: root transform, local spine and
// arm rotations, and two-bone IK for limbs reaching a target.
class PoseBuilder {
 public:
  explicit PoseBuilder(const Rig& rig)
      : rig_(rig), frame_(static_cast<size_t>(rig.skeleton.channel_count), 0.0), prev_(frame_.size(), 0.0) {
    // Unset joints rest at identity.
  }

  void root(const Eigen::Vector3d& pos, const Eigen::Matrix3d& r) {
    const Joint& j = rig_.skeleton.joints[static_cast<size_t>(rig_.hips)];
    for (int k = 0; k < 3; ++k) frame_[static_cast<size_t>(j.first_channel + k)] = pos[k];
    local(rig_.hips, r);
  }

  void local(int joint, const Eigen::Matrix3d& r) {
    const Joint& j = rig_.skeleton.joints[static_cast<size_t>(joint)];
    std::array<int, 3> axes{}, cols{};
    int n = 0;
    for (size_t c = 0; c < j.channels.size(); ++c)
      if (is_rotation(j.channels[c])) {
        axes[static_cast<size_t>(n)] = channel_axis(j.channels[c]);
        cols[static_cast<size_t>(n)] = j.first_channel + static_cast<int>(c);
        ++n;
      }
    Eigen::Vector3d near(prev_[static_cast<size_t>(cols[0])], prev_[static_cast<size_t>(cols[1])],
                         prev_[static_cast<size_t>(cols[2])]);
    // Of the two Euler solutions the one closest to the previous frame (a
    // knee bent past 90° stays (0, 120, 0), not (180, 60, 180)), written
    // within ±180°.
    Eigen::Vector3d e = matrix_to_euler(r, axes, near);
    for (int k = 0; k < 3; ++k) e[k] = std::remainder(e[k], 2 * kPi);
    for (size_t k = 0; k < 3; ++k) {
      prev_[static_cast<size_t>(cols[k])] = e[static_cast<Eigen::Index>(k)];
      frame_[static_cast<size_t>(cols[k])] = e[static_cast<Eigen::Index>(k)] / kDeg;
    }
  }

  WorldPose world() const {
    WorldPose w;
    forward_kinematics(rig_.skeleton, frame_.data(), w);
    return w;
  }

  // Places upper -> mid -> end so the end joint reaches `target` (pulled in
  // when out of reach), bending towards `pole` (world); `end_world` sets the
  // end joint's world orientation.
  void reach(int upper, int mid, int end, const Eigen::Vector3d& target, const Eigen::Vector3d& pole,
             std::optional<Eigen::Matrix3d> end_world = std::nullopt) {
    const auto& joints = rig_.skeleton.joints;
    WorldPose w = world();
    const Joint& ju = joints[static_cast<size_t>(upper)];
    Eigen::Matrix3d parent_rot = w.rotation[static_cast<size_t>(ju.parent)];
    Eigen::Vector3d p0 = w.position[static_cast<size_t>(upper)];
    // The bone vectors: upper->mid is mid's OFFSET, mid->end is the offset
    // of end's child (the hand or foot's own bone) or end's offset.
    Eigen::Vector3d o1 = joints[static_cast<size_t>(mid)].offset;
    Eigen::Vector3d o2 = joints[static_cast<size_t>(end)].offset;
    double l1 = o1.norm(), l2 = o2.norm();
    Eigen::Vector3d d = target - p0;
    double dist = std::clamp(d.norm(), std::abs(l1 - l2) + 1e-3, (l1 + l2) * 0.9995);
    Eigen::Vector3d n = d.normalized();
    double cos_a = std::clamp((l1 * l1 + dist * dist - l2 * l2) / (2 * l1 * dist), -1.0, 1.0);
    double sin_a = std::sqrt(1 - cos_a * cos_a);
    Eigen::Vector3d side = pole - pole.dot(n) * n;
    if (side.norm() < 1e-9) side = n.unitOrthogonal();
    side.normalize();
    Eigen::Vector3d m = p0 + l1 * (cos_a * n + sin_a * side);
    Eigen::Vector3d t = p0 + dist * n;
    // Both bones lie in the bend plane; their frames share its normal (the
    // hinge), so the middle joint turns about the hinge only and neither
    // bone twists when it points along the pole.  The rest pose bends
    // towards ±Z (forward for knees, backward for elbows).
    const Eigen::Vector3d ref = Eigen::Vector3d::UnitZ() * (pole.dot(Eigen::Vector3d::UnitZ()) >= 0 ? 1.0 : -1.0);
    Eigen::Vector3d hinge = n.cross(side).normalized();
    auto hinge_frame = [](const Eigen::Vector3d& bone, const Eigen::Vector3d& h) {
      Eigen::Matrix3d f;
      f.col(0) = bone.normalized();
      f.col(2) = (h - h.dot(f.col(0)) * f.col(0)).normalized();
      f.col(1) = f.col(2).cross(f.col(0));
      return f;
    };
    Eigen::Vector3d rest_hinge = o1.cross(ref).normalized();
    Eigen::Matrix3d w1 = hinge_frame(m - p0, hinge) * hinge_frame(o1, rest_hinge).transpose();
    Eigen::Matrix3d w2 = hinge_frame(t - m, hinge) * hinge_frame(o2, rest_hinge).transpose();
    local(upper, parent_rot.transpose() * w1);
    local(mid, w1.transpose() * w2);
    if (end_world) local(end, w2.transpose() * *end_world);
  }

  Eigen::RowVectorXd row() const {
    Eigen::RowVectorXd r(static_cast<Eigen::Index>(frame_.size()));
    // Four decimals: the committed BVH text stays short and reads back to
    // exactly these numbers.
    for (size_t i = 0; i < frame_.size(); ++i) r[static_cast<Eigen::Index>(i)] = std::round(frame_[i] * 1e4) / 1e4;
    return r;
  }

 private:
  const Rig& rig_;
  std::vector<double> frame_;
  std::vector<double> prev_;  // radians, for continuous Euler angles
};

Clip make_clip(const Rig& rig, const std::string& name, const std::vector<Eigen::RowVectorXd>& rows) {
  Clip c;
  c.name = name;
  c.source_path = "(built-in sample " + name + ")";
  c.skeleton = rig.skeleton;
  c.frame_time = kFrameTime;
  c.frames.resize(static_cast<Eigen::Index>(rows.size()), rig.skeleton.channel_count);
  for (size_t i = 0; i < rows.size(); ++i) c.frames.row(static_cast<Eigen::Index>(i)) = rows[i];
  return c;
}

// A foot resting flat with its ankle at `flat_ankle`, pitched by `pitch`
// degrees (positive: heel up) about the heel (pitch < 0) or the ball (> 0).
void rocker(const Eigen::Vector3d& flat_ankle, double pitch, Eigen::Vector3d& ankle, Eigen::Matrix3d& rot_out) {
  Eigen::Vector3d pivot = flat_ankle + (pitch < 0 ? kHeel : kBall);
  rot_out = rx(pitch);
  ankle = pivot + rot_out * (flat_ankle - pivot);
}

// Arms hanging with a forward swing (degrees, + forward) and elbow bend.
void arm_swing(PoseBuilder& b, const Rig& rig, int side, double swing, double elbow, double abduct = 6.0) {
  double m = side == 0 ? 1.0 : -1.0;
  b.local(rig.uparm[side], rot(-swing, 0, m * abduct));
  b.local(rig.lowarm[side], rot(-elbow));
  b.local(rig.hand[side], rot(-5));
}

}  // namespace

Skeleton sample_skeleton() { return build_skeleton(); }

// ---------------------------------------------------------------------------
// Walk: 3 cycles of 1.1 s at 1 m/s along +Z.  Each foot is planted for 62%
// of the cycle (heel strike, flat, push-off over the ball) and swings for
// 38%; the pelvis bobs twice per cycle, sways over the stance foot and turns
// with the swinging leg; the chest counter-rotates and the arms swing
// opposite to the legs.
Clip sample_walk() {
  Rig rig = make_rig();
  PoseBuilder b(rig);
  const double period = 1.1, speed = 100.0, stance = 0.62;
  const int frames = 99;
  std::vector<Eigen::RowVectorXd> rows;
  // Frame 0 is the right foot's mid-stance (legs passing), a neutral base
  // pose for the maps.
  const double t0 = 0.31 * period;
  for (int f = 0; f < frames; ++f) {
    double t = t0 + f * kFrameTime;
    double phase_r = std::fmod(t / period, 1.0);
    double hip_z = speed * t;
    Eigen::Vector3d root(-2.5 * std::sin(2 * kPi * (phase_r - 0.06)),
                         93.5 + 1.8 * std::cos(2 * kPi * (2 * phase_r - 0.5)), hip_z);
    double yaw = 5.0 * std::cos(2 * kPi * phase_r);  // right hip forward at right heel strike
    double roll = 2.0 * std::sin(2 * kPi * phase_r);
    b.root(root, rot(3.0, yaw, roll));
    b.local(rig.chest, rot(2.0, -2.2 * yaw, -roll));
    b.local(rig.neck, rot(0.0, 0.6 * yaw));
    b.local(rig.head, rot(-4.0, 0.4 * yaw));
    for (int side = 0; side < 2; ++side) {
      double m = side == 0 ? 1.0 : -1.0;
      double phase = std::fmod(phase_r + (side == 0 ? 0.5 : 0.0) + 1.0, 1.0);
      // Cycle index of this foot's current stance (or the stance it is
      // swinging towards) and the flat-foot ankle position of a stance.
      double cycle = std::floor(t / period + (side == 0 ? 0.5 : 0.0));
      double start = side == 0 ? -0.5 : 0.0;  // stance start times in cycles
      auto plant = [&](double c) {
        double strike_time = (c + start) * period;
        return Eigen::Vector3d(m * 10.0, kAnkle, speed * (strike_time + 0.25 * period) - 3.0);
      };
      Eigen::Vector3d ankle;
      Eigen::Matrix3d foot_rot;
      if (phase < stance) {
        double s = phase / stance;
        double pitch = s < 0.12 ? lerp(-12.0, 0.0, smooth(s / 0.12)) : s > 0.65 ? 32.0 * smooth((s - 0.65) / 0.35) : 0.0;
        rocker(plant(cycle), pitch, ankle, foot_rot);
      } else {
        double u = (phase - stance) / (1.0 - stance);
        Eigen::Vector3d a0, a1;
        Eigen::Matrix3d r0, r1;
        rocker(plant(cycle), 32.0, a0, r0);
        rocker(plant(cycle + 1), -12.0, a1, r1);
        ankle = lerp(a0, a1, smooth(u));
        ankle.y() += 9.0 * std::sin(kPi * std::pow(u, 0.8));
        double pitch = lerp(32.0, -12.0, smooth(u * 1.15));
        foot_rot = rx(pitch);
      }
      b.reach(rig.upleg[side], rig.lowleg[side], rig.foot[side], ankle, Eigen::Vector3d(m * 0.15, 0, 1), foot_rot);
      // Arms swing opposite to the legs: this side's arm is forward when the
      // other leg is (phase 0.5 of this foot = the other's heel strike).
      double forward = -std::cos(2 * kPi * phase);  // +1 when this leg is back
      b.local(rig.collar[side], rot(0, 0, m * 2.0));
      arm_swing(b, rig, side, 18.0 * forward, 14.0 + 10.0 * std::max(0.0, forward));
    }
    rows.push_back(b.row());
  }
  return make_clip(rig, "walk", rows);
}

// ---------------------------------------------------------------------------
// Jump down: a leap off a 60 cm ledge (ankles at z = 0, edge at z = 12).
// Stand, dip into a crouch with the arms swung back, push off the right foot
// driving the left knee up and the right arm forward (the takeoff stride),
// tuck both knees in the air with the right arm flung up and the left arm
// forward for balance, reach down for the ground about 1.2 m ahead, absorb
// the landing in a deep squat, stand.
Clip sample_jump_down() {
  Rig rig = make_rig();
  PoseBuilder b(rig);
  const double ledge = 60.0, g = 980.0;
  const double t_crouch0 = 0.45, t_crouch1 = 0.9, t_takeoff = 1.2;
  const Eigen::Vector3d stand_root(0, ledge + 96.0, 0);
  const Eigen::Vector3d crouch_root(0, ledge + 70.0, -3.0);
  const Eigen::Vector3d takeoff_root(0, ledge + 106.0, 22.0);
  // The push accelerates (u²), so the take-off velocity is its end slope and
  // the flight continues it without a kink.
  const double vz = 2.0 * (takeoff_root.z() - crouch_root.z()) / (t_takeoff - t_crouch1);
  const double vy = 2.0 * (takeoff_root.y() - crouch_root.y()) / (t_takeoff - t_crouch1);
  const double land_height = 98.0;
  // Flight time until the root is at landing height above the ground.
  const double drop = takeoff_root.y() - land_height;
  const double flight = (vy + std::sqrt(vy * vy + 2 * g * drop)) / g;
  const double t_land = t_takeoff + flight;
  const Eigen::Vector3d land_root(0, land_height, takeoff_root.z() + vz * flight);
  const double t_squat = t_land + 0.3, t_stand = t_squat + 0.75;
  const int frames = static_cast<int>(std::round((t_stand + 0.3) / kFrameTime));
  const std::array<Eigen::Vector3d, 2> on_ledge = {Eigen::Vector3d(10, ledge + kAnkle, 0), Eigen::Vector3d(-10, ledge + kAnkle, 0)};
  const std::array<Eigen::Vector3d, 2> on_ground = {Eigen::Vector3d(11, kAnkle, land_root.z() + 4.0),
                                                    Eigen::Vector3d(-11, kAnkle, land_root.z() + 4.0)};
  // Ankles relative to the root: the left knee driven up at take-off, both
  // knees tucked in the air.
  const Eigen::Vector3d knee_drive(10, -62, 37), tuck_left(10, -28, 14), tuck_right(-10, -34, 6),
      trail_right(-10, -74, -40);
  // Arm swing (degrees forward) per side [left, right].
  const std::array<double, 2> arm_back = {-20.0, -35.0}, arm_push = {-8.0, 115.0}, arm_air = {95.0, 165.0};
  std::vector<Eigen::RowVectorXd> rows;
  for (int f = 0; f < frames; ++f) {
    double t = f * kFrameTime;
    Eigen::Vector3d root;
    double pitch = 0, chest = 0, head = 0;
    std::array<double, 2> arm{}, elbow{};
    std::array<Eigen::Vector3d, 2> ankle;
    std::array<Eigen::Matrix3d, 2> foot;
    if (t < t_takeoff) {
      double c = ramp(t, t_crouch0, t_crouch1);  // down into the crouch
      double e = std::pow(clamp01((t - t_crouch1) / (t_takeoff - t_crouch1)), 2.0);  // the push
      double k = ramp(t, t_crouch1, t_takeoff);
      root = lerp(lerp(stand_root, crouch_root, c), takeoff_root, e);
      root.y() += 0.6 * std::sin(2 * kPi * t / 1.5) * (1 - c);  // breathing while standing
      pitch = lerp(22.0 * c, 23.0, k);
      chest = lerp(8.0 * c, 14.0, k);
      head = -0.8 * (pitch + chest) * c;
      for (size_t s = 0; s < 2; ++s) {
        arm[s] = lerp(arm_back[s] * c, arm_push[s], k);
        elbow[s] = lerp(10 + 12 * c, s == 1 ? 25.0 : 14.0, k);
      }
      // Right foot: heel up over the ball as the push ends; left foot: leaves
      // the ledge with the knee driven forward.
      rocker(on_ledge[1], 45.0 * e, ankle[1], foot[1]);
      rocker(on_ledge[0], 20.0 * k, ankle[0], foot[0]);
      ankle[0] = lerp(ankle[0], root + knee_drive, std::pow(k, 1.5));
      foot[0] = rx(lerp(0.0, 25.0, k));
    } else if (t < t_land) {
      double tau = t - t_takeoff;
      double u = tau / flight;
      root = takeoff_root + Eigen::Vector3d(0, vy * tau - 0.5 * g * tau * tau, vz * tau);
      double tuck = ramp(u, 0.18, 0.36), reach = ramp(u, 0.76, 1.0), fling = ramp(u, 0.16, 0.36);
      pitch = lerp(23.0, 25.0, tuck);
      chest = lerp(14.0, 17.0, tuck) * (1 - 0.5 * reach);
      head = -10.0;
      for (size_t s = 0; s < 2; ++s) {
        arm[s] = lerp(arm_push[s], arm_air[s], fling) * (1 - 0.3 * reach);
        elbow[s] = s == 1 ? lerp(25.0, 8.0, fling) : 20.0;
        Eigen::Vector3d at_takeoff = s == 0 ? knee_drive
                                            : lerp(Eigen::Vector3d(on_ledge[1] + kBall + rx(45.0) * (-kBall) - takeoff_root),
                                                   trail_right, ramp(u, 0.0, 0.1));
        Eigen::Vector3d tucked = s == 0 ? tuck_left : tuck_right;
        Eigen::Vector3d rel_land = on_ground[s] - land_root;
        Eigen::Vector3d rel = lerp(lerp(at_takeoff, tucked, tuck), rel_land, reach);
        ankle[s] = root + rel;
        double toe = s == 0 ? 25.0 : 45.0;
        foot[s] = rx(lerp(lerp(toe, 30.0, tuck), 0.0, reach));
      }
    } else {
      double a = 1.0 - std::pow(1.0 - clamp01((t - t_land) / (t_squat - t_land)), 3.0);  // absorb, decelerating
      double r = ramp(t, t_squat, t_stand);  // recover
      Eigen::Vector3d squat(0, 64.0, land_root.z() + 8.0);
      Eigen::Vector3d stand(0, 96.0, land_root.z() + 6.0);
      root = lerp(lerp(land_root, squat, a), stand, r);
      pitch = lerp(lerp(22.0, 38.0, a), 2.0, r);
      chest = lerp(lerp(8.0, 14.0, a), 0.0, r);
      head = -0.7 * (pitch + chest);
      for (size_t s = 0; s < 2; ++s) {
        arm[s] = lerp(lerp(0.7 * arm_air[s], 40.0, a), 4.0, r);
        elbow[s] = lerp(lerp(s == 1 ? 8.0 : 20.0, 35.0, a), 10.0, r);
        ankle[s] = on_ground[s];
        foot[s] = Eigen::Matrix3d::Identity();
      }
    }
    b.root(root, rot(pitch));
    b.local(rig.chest, rot(chest));
    b.local(rig.neck, rot(0.3 * head));
    b.local(rig.head, rot(0.7 * head));
    for (int s = 0; s < 2; ++s) {
      double m = s == 0 ? 1.0 : -1.0;
      auto i = static_cast<size_t>(s);
      b.reach(rig.upleg[s], rig.lowleg[s], rig.foot[s], ankle[i], Eigen::Vector3d(m * 0.25, 0, 1), foot[i]);
      b.local(rig.collar[s], rot(0, 0, m * 2.0));
      arm_swing(b, rig, s, arm[i], elbow[i], 10.0);
    }
    rows.push_back(b.row());
  }
  return make_clip(rig, "jump_down", rows);
}

// ---------------------------------------------------------------------------
// Ladder climb: a vertical ladder 36 cm in front (rungs every 30 cm).  Four
// half-cycles of 0.9 s: the lower foot steps up two rungs past the other,
// the legs push the body up one rung, and the opposite (contralateral) lower
// hand moves up two rungs past the other hand; 120 cm in all.
Clip sample_climb_ladder() {
  Rig rig = make_rig();
  PoseBuilder b(rig);
  const double rung = 30.0, ladder_z = 36.0, half = 0.9;
  const int halves = 4;
  const int frames = static_cast<int>(std::round(halves * half / kFrameTime));
  // Rung indices at the start: hands left 6, right 7; feet right 1, left 2.
  // Half-cycle i moves the left hand and right foot (i even) or the right
  // hand and left foot (i odd), each two rungs up.
  auto hand_rung = [&](int side, int i) {  // rung after i half-cycles
    int start = side == 0 ? 6 : 7;
    int moves = side == 0 ? (i + 1) / 2 : i / 2;
    return start + 2 * moves;
  };
  auto foot_rung = [&](int side, int i) {
    int start = side == 1 ? 1 : 2;
    int moves = side == 1 ? (i + 1) / 2 : i / 2;
    return start + 2 * moves;
  };
  auto grip = [&](int side, int k) {
    double m = side == 0 ? 1.0 : -1.0;
    return Eigen::Vector3d(m * 20.0, k * rung + 1.0, ladder_z - 6.0);  // wrist just above and behind the rung
  };
  auto step = [&](int side, int k) {
    double m = side == 0 ? 1.0 : -1.0;
    return Eigen::Vector3d(m * 11.0, k * rung + kAnkle, ladder_z - kBall.z());  // ball of the foot on the rung
  };
  std::vector<Eigen::RowVectorXd> rows;
  for (int f = 0; f < frames; ++f) {
    double t = f * kFrameTime;
    int i = std::min(static_cast<int>(t / half), halves - 1);
    double u = t / half - i;
    int moving_hand = i % 2 == 0 ? 0 : 1;
    int moving_foot = 1 - moving_hand;
    double rise = ramp(u, 0.05, 0.7);
    Eigen::Vector3d root(1.5 * (moving_hand == 0 ? -1 : 1) * bump(u, 0, 1), 121.0 + rung * (i + rise),
                         2.0 - 2.0 * bump(u, 0.0, 0.4));
    b.root(root, rot(6.0 + 4.0 * bump(u, 0.0, 0.4), 0, 0));
    b.local(rig.chest, rot(4.0, 0, 0));
    b.local(rig.neck, rot(-6.0));
    b.local(rig.head, rot(-18.0 + 8.0 * bump(u, 0.0, 0.4) - 6.0 * bump(u, 0.5, 0.95),
                          6.0 * (moving_hand == 0 ? 1 : -1) * bump(u, 0.5, 0.95)));
    for (int s = 0; s < 2; ++s) {
      double m = s == 0 ? 1.0 : -1.0;
      b.local(rig.collar[s], rot(0, 0, m * (6.0 + 6.0 * (s == moving_hand ? bump(u, 0.5, 0.95) : 0.0))));
      Eigen::Vector3d hand = grip(s, hand_rung(s, i));
      if (s == moving_hand) {
        double h = ramp(u, 0.5, 0.95);
        hand = lerp(grip(s, hand_rung(s, i)), grip(s, hand_rung(s, i + 1)), h);
        hand.z() -= 10.0 * bump(u, 0.5, 0.95);  // away from the ladder while moving
      }
      b.reach(rig.uparm[s], rig.lowarm[s], rig.hand[s], hand, Eigen::Vector3d(m * 0.35, -1.0, -0.3),
              std::optional<Eigen::Matrix3d>(rx(-70.0)));  // hand hooked over the rung
      Eigen::Vector3d foot = step(s, foot_rung(s, i));
      double pitch = 0.0;
      if (s == moving_foot) {
        double h = ramp(u, 0.0, 0.45);
        foot = lerp(step(s, foot_rung(s, i)), step(s, foot_rung(s, i + 1)), h);
        foot.z() -= 14.0 * bump(u, 0.0, 0.4);
        foot.y() += 6.0 * bump(u, 0.0, 0.4);
        pitch = 20.0 * bump(u, 0.0, 0.3);
      }
      b.reach(rig.upleg[s], rig.lowleg[s], rig.foot[s], foot, Eigen::Vector3d(m * 0.35, 0, 1),
              std::optional<Eigen::Matrix3d>(rx(pitch)));
    }
    rows.push_back(b.row());
  }
  return make_clip(rig, "climb_ladder", rows);
}

std::vector<Clip> sample_clips() { return {sample_walk(), sample_jump_down(), sample_climb_ladder()}; }

std::vector<std::string> sample_file_names() { return {"walk.bvh", "jump_down.bvh", "climb_ladder.bvh"}; }

std::vector<Clip> load_samples(const std::filesystem::path& dir, int* generated) {
  std::vector<Clip> clips;
  auto names = sample_file_names();
  int made = 0;
  for (size_t i = 0; i < names.size(); ++i) {
    std::filesystem::path p = dir.empty() ? std::filesystem::path() : dir / names[i];
    if (!p.empty() && std::filesystem::is_regular_file(p)) {
      clips.push_back(read_bvh(p));
      continue;
    }
    ++made;
    clips.push_back(i == 0 ? sample_walk() : i == 1 ? sample_jump_down() : sample_climb_ladder());
  }
  if (generated) *generated = made;
  return clips;
}

}  // namespace posemap::motion
