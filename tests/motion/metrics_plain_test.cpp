// A second, plain implementation of the motion quality figures (metrics.h),
// checked against posemap's on real clips of every rig in ../shared/mocap
// (skipped, saying so, when it is absent).  Everything here is written out
// from the definitions: forward kinematics from the BVH channels (Euler
// angles in each joint's listed order, OFFSETs, position channels), the legs
// named per rig, and every figure by plain loops over frames and joints.
// Only the parsed hierarchy and channel values come from posemap (read_bvh).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "motion/bvh.h"
#include "motion/metrics.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

using Vec = Eigen::Vector3d;
using Mat = Eigen::Matrix3d;

// An elementary rotation by `deg` degrees about axis 0, 1 or 2, by hand.
Mat axis_rotation(int axis, double deg) {
  const double r = deg * M_PI / 180.0, c = std::cos(r), s = std::sin(r);
  Mat m;
  if (axis == 0) m << 1, 0, 0, 0, c, -s, 0, s, c;
  else if (axis == 1) m << c, 0, s, 0, 1, 0, -s, 0, c;
  else m << c, -s, 0, s, c, 0, 0, 0, 1;
  return m;
}

// World positions [frame][joint]: local = translate(t) · R, R the product of
// the rotation channels in the order listed (Z Y X gives Rz · Ry · Rx); t the
// OFFSET plus the position channels, or, where the file's position channels
// repeat the OFFSET (`replace`), the channel values on the axes they name.
std::vector<std::vector<Vec>> plain_fk(const Clip& clip, bool replace) {
  const auto& joints = clip.skeleton.joints;
  std::vector<std::vector<Vec>> out(static_cast<size_t>(clip.frame_count()), std::vector<Vec>(joints.size()));
  std::vector<Mat> world_r(joints.size());
  for (int f = 0; f < clip.frame_count(); ++f) {
    for (size_t j = 0; j < joints.size(); ++j) {
      const Joint& jt = joints[j];
      Vec t = jt.offset;
      Mat r = Mat::Identity();
      for (size_t k = 0; k < jt.channels.size(); ++k) {
        const double v = clip.frames(f, jt.first_channel + static_cast<int>(k));
        switch (jt.channels[k]) {
          case Channel::Xposition: t.x() = replace ? v : t.x() + v; break;
          case Channel::Yposition: t.y() = replace ? v : t.y() + v; break;
          case Channel::Zposition: t.z() = replace ? v : t.z() + v; break;
          case Channel::Xrotation: r = r * axis_rotation(0, v); break;
          case Channel::Yrotation: r = r * axis_rotation(1, v); break;
          case Channel::Zrotation: r = r * axis_rotation(2, v); break;
        }
      }
      if (jt.parent < 0) {
        out[static_cast<size_t>(f)][j] = t;
        world_r[j] = r;
      } else {
        const auto p = static_cast<size_t>(jt.parent);
        out[static_cast<size_t>(f)][j] = out[static_cast<size_t>(f)][p] + world_r[p] * t;
        world_r[j] = world_r[p] * r;
      }
    }
  }
  return out;
}

int joint(const Clip& c, const std::string& name) {
  for (size_t j = 0; j < c.skeleton.joints.size(); ++j)
    if (c.skeleton.joints[j].name == name) return static_cast<int>(j);
  ADD_FAILURE() << "no joint " << name;
  return 0;
}

struct PlainLeg {
  int hip, knee, ankle;
  std::vector<int> foot;  // the ankle and everything below it
};

// The value of rank floor(p (n - 1)) of the sorted values.
double rank_percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(std::floor(p * static_cast<double>(v.size() - 1)))];
}
double average(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

struct PlainFigures {
  double fastest_p99 = 0, fastest_max = 0, straight_share = 0, slide_h_mean = 0, slide_hs_mean = 0, flight = 0,
         travel = 0, travel_speed = 0, floor = 0;
};

PlainFigures plain_figures(const Clip& clip, bool replace, int root, const std::vector<PlainLeg>& legs) {
  const auto pos = plain_fk(clip, replace);
  const int n = clip.frame_count();
  const double dt = clip.frame_time;
  // cm per unit: a 170 cm figure whose thigh + shin is 0.491 of its height.
  double leg_length = 0;
  for (const auto& l : legs)
    leg_length += (clip.skeleton.joints[static_cast<size_t>(l.knee)].offset.norm() +
                   clip.skeleton.joints[static_cast<size_t>(l.ankle)].offset.norm()) /
                  static_cast<double>(legs.size());
  const double cm = 170.0 * 0.491 / leg_length;
  PlainFigures out;
  // Floor: the lowest foot point over the clip (Y up).
  out.floor = 1e300;
  for (int f = 0; f < n; ++f)
    for (const auto& l : legs)
      for (int j : l.foot) out.floor = std::min(out.floor, pos[f][j].y());
  // Fastest joint per step.
  std::vector<double> fastest;
  for (int f = 0; f + 1 < n; ++f) {
    double m = 0;
    for (size_t j = 0; j < pos[f].size(); ++j) m = std::max(m, (pos[f + 1][j] - pos[f][j]).norm() / dt);
    fastest.push_back(m);
  }
  out.fastest_p99 = rank_percentile(fastest, 0.99);
  out.fastest_max = *std::max_element(fastest.begin(), fastest.end());
  // Straight knees.
  int straight = 0;
  for (int f = 0; f < n; ++f) {
    bool any = false;
    for (const auto& l : legs) {
      Vec a = pos[f][l.hip] - pos[f][l.knee], b = pos[f][l.ankle] - pos[f][l.knee];
      double deg = std::acos(std::clamp(a.dot(b) / (a.norm() * b.norm()), -1.0, 1.0)) * 180.0 / M_PI;
      if (deg >= 178.0) any = true;
    }
    if (any) ++straight;
  }
  out.straight_share = static_cast<double>(straight) / n;
  // Lowest foot joint and its height in cm per leg and frame.
  auto lowest = [&](const PlainLeg& l, int f) {
    int best = l.foot[0];
    for (int j : l.foot)
      if (pos[f][j].y() < pos[f][best].y()) best = j;
    return best;
  };
  auto horizontal = [](Vec d) { return std::hypot(d.x(), d.z()); };
  std::vector<double> slide_h, slide_hs;
  for (const auto& l : legs) {
    std::vector<bool> down(n), slow_down(n);
    for (int f = 0; f < n; ++f) {
      int j = lowest(l, f);
      down[f] = (pos[f][j].y() - out.floor) * cm < 3.0;
      int a = f > 0 ? f - 1 : f, b = f + 1 < n ? f + 1 : f;
      double speed_cm = b > a ? horizontal(pos[b][j] - pos[a][j]) / ((b - a) * dt) * cm : 0.0;
      slow_down[f] = down[f] && speed_cm < 50.0;
    }
    for (int f = 0; f + 1 < n; ++f) {
      int j = lowest(l, f);
      double v = horizontal(pos[f + 1][j] - pos[f][j]) / dt;
      if (down[f] && down[f + 1]) slide_h.push_back(v);
      if (slow_down[f] && slow_down[f + 1]) slide_hs.push_back(v);
    }
  }
  out.slide_h_mean = average(slide_h);
  out.slide_hs_mean = average(slide_hs);
  // Levitation: the longest run of frames with both feet over 5 cm.
  int run = 0, longest = 0;
  for (int f = 0; f < n; ++f) {
    bool up = true;
    for (const auto& l : legs) up = up && (pos[f][lowest(l, f)].y() - out.floor) * cm > 5.0;
    run = up ? run + 1 : 0;
    longest = std::max(longest, run);
  }
  out.flight = longest * dt;
  // Root travel on the ground plane (X, Z).
  for (int f = 0; f + 1 < n; ++f) out.travel += horizontal(pos[f + 1][root] - pos[f][root]);
  out.travel_speed = out.travel / ((n - 1) * dt);
  return out;
}

struct PlainRig {
  const char* file;
  bool replace;  // the position channels repeat the OFFSET (Bandai, per the mocap README)
  const char* root;
  const char* hip[2];
  const char* knee[2];
  const char* ankle[2];
};

TEST(MetricsPlain, APlainImplementationAgreesOnEveryRig) {
  POSEMAP_REQUIRE_MOCAP();
  const PlainRig rigs[] = {
      {"cmu_mb/02_01.bvh", false, "Hips", {"LeftUpLeg", "RightUpLeg"}, {"LeftLeg", "RightLeg"}, {"LeftFoot", "RightFoot"}},
      {"cmu_mb/49_04.bvh", false, "Hips", {"LeftUpLeg", "RightUpLeg"}, {"LeftLeg", "RightLeg"}, {"LeftFoot", "RightFoot"}},
      {"cmu_max/131_03.bvh", false, "Hips", {"LeftHip", "RightHip"}, {"LeftKnee", "RightKnee"}, {"LeftAnkle", "RightAnkle"}},
      {"cmu_daz/02_03.bvh", false, "hip", {"lThigh", "rThigh"}, {"lShin", "rShin"}, {"lFoot", "rFoot"}},
      {"bandai/dataset-1_walk_normal_001.bvh", true, "Hips", {"UpperLeg_L", "UpperLeg_R"}, {"LowerLeg_L", "LowerLeg_R"},
       {"Foot_L", "Foot_R"}},
      {"misc/sprint.bvh", false, "Hips", {"LeftUpLeg", "RightUpLeg"}, {"LeftLowLeg", "RightLowLeg"},
       {"LeftFoot", "RightFoot"}},
  };
  for (const PlainRig& rig : rigs) {
    SCOPED_TRACE(rig.file);
    Clip clip = read_bvh(testing::mocap_dir() / rig.file);
    if (first_frame_is_tpose(clip)) {
      FrameMatrix rest = clip.frames.bottomRows(clip.frame_count() - 1);
      clip.frames = rest;
    }
    ASSERT_EQ(clip.skeleton.position_reading == PositionReading::Replace, rig.replace);
    std::vector<PlainLeg> legs;
    for (int side = 0; side < 2; ++side) {
      PlainLeg l{joint(clip, rig.hip[side]), joint(clip, rig.knee[side]), joint(clip, rig.ankle[side]), {}};
      for (size_t j = 0; j < clip.skeleton.joints.size(); ++j)
        for (int a = static_cast<int>(j); a >= 0; a = clip.skeleton.joints[static_cast<size_t>(a)].parent)
          if (a == l.ankle) {
            l.foot.push_back(static_cast<int>(j));
            break;
          }
      legs.push_back(l);
    }
    const int root = joint(clip, rig.root);
    PlainFigures want = plain_figures(clip, rig.replace, root, legs);

    MetricsReport rep = compare_motion(clip, {});
    const Figure& fig = rep.figure;
    // posemap finds the same figure from the geometry.
    ASSERT_EQ(fig.legs.size(), 2u);
    EXPECT_EQ(fig.root, root);
    EXPECT_EQ(fig.up_axis, 1);
    for (int side = 0; side < 2; ++side) {
      // The legs in either order.
      const LegChain& leg = fig.legs[0].ankle == legs[side].ankle ? fig.legs[0] : fig.legs[1];
      EXPECT_EQ(leg.hip, legs[side].hip);
      EXPECT_EQ(leg.knee, legs[side].knee);
      EXPECT_EQ(leg.ankle, legs[side].ankle);
      auto a = leg.foot, b = legs[side].foot;
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      EXPECT_EQ(a, b);
    }
    EXPECT_NEAR(rep.floor, want.floor, 1e-9 * fig.leg_length);
    const MotionMetrics& m = rep.clip;
    auto near = [](double got, double expect) { EXPECT_NEAR(got, expect, 1e-9 * std::max(1.0, std::abs(expect))); };
    near(m.fastest_speed_p99, want.fastest_p99);
    near(m.fastest_speed_max, want.fastest_max);
    near(m.straight_knee_share, want.straight_share);
    near(m.slide_height_mean, want.slide_h_mean);
    near(m.slide_height_speed_mean, want.slide_hs_mean);
    near(m.levitation_max, want.flight);
    near(m.root_travel, want.travel);
    near(m.root_travel_speed, want.travel_speed);
    const double cm = fig.cm_per_unit;
    std::printf("  %-40s fastest p99 %.1f max %.1f cm/s | straight knees %.4f | slide (3 cm) %.2f, (3 cm & 50 cm/s) "
                "%.2f cm/s | flight %.3f s | travel %.1f cm at %.1f cm/s | pops %d of %d\n",
                rig.file, m.fastest_speed_p99 * cm, m.fastest_speed_max * cm, m.straight_knee_share,
                m.slide_height_mean * cm, m.slide_height_speed_mean * cm, m.levitation_max, m.root_travel * cm,
                m.root_travel_speed * cm, m.pops, m.steps);
  }
}

}  // namespace
}  // namespace posemap::motion
