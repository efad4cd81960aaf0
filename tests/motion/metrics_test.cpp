// Motion metrics and the leg IK on real shared clips (skipped, saying so,
// when ../shared/mocap is absent) and on the built-in samples.
#include "motion/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "base/error.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "motion/leg_ik.h"
#include "motion/samples.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

Clip read_motion(const std::string& rel) {
  Clip c = read_bvh(testing::mocap_dir() / rel);
  if (first_frame_is_tpose(c)) {
    FrameMatrix rest = c.frames.bottomRows(c.frame_count() - 1);
    c.frames = rest;
  }
  return c;
}

std::string joint_name(const Clip& c, int j) { return c.skeleton.joints[static_cast<size_t>(j)].name; }

TEST(Metrics, FindsTheLegsUpAxisAndUnitsOfEveryRig) {
  POSEMAP_REQUIRE_MOCAP();
  struct Rig {
    const char* file;
    const char* ankle_word;  // in both ankle names
    double cm_per_unit;      // known: CMU MotionBuilder/3dsMax 5.6444 (README), Bandai cm; 0: not documented
  };
  for (const Rig& rig : {Rig{"cmu_mb/02_01.bvh", "Foot", 5.6444}, Rig{"cmu_max/131_01.bvh", "Ankle", 5.6444},
                         Rig{"cmu_daz/02_03.bvh", "Foot", 0.0}, Rig{"bandai/dataset-1_walk_normal_001.bvh", "Foot", 1.0},
                         Rig{"misc/sprint.bvh", "Foot", 0.0}}) {
    SCOPED_TRACE(rig.file);
    Clip c = read_motion(rig.file);
    Figure f = analyse_figure({&c});
    EXPECT_EQ(f.up_axis, 1);  // every shared rig is Y up
    ASSERT_EQ(f.legs.size(), 2u);
    for (const auto& l : f.legs) {
      EXPECT_NE(joint_name(c, l.ankle).find(rig.ankle_word), std::string::npos) << joint_name(c, l.ankle);
      EXPECT_EQ(c.skeleton.joints[static_cast<size_t>(l.knee)].parent, l.hip);
      EXPECT_EQ(c.skeleton.joints[static_cast<size_t>(l.ankle)].parent, l.knee);
    }
    // The 170 cm assumption lands within 15% of the rigs whose units are known.
    if (rig.cm_per_unit > 0) {
      EXPECT_NEAR(f.cm_per_unit / rig.cm_per_unit, 1.0, 0.15) << f.cm_per_unit;
    }
  }
}

TEST(Metrics, TheRootIsTheJointThatCarriesTheTravelInEveryClip) {
  POSEMAP_REQUIRE_MOCAP();
  // Bandai's dash carries its travel in joint_Root (Hips sways below it),
  // its walk in Hips.  Pooled, the root is Hips: not joint_Root, which made
  // Hips a bone 92 to 240 cm long and put the legs' hips above the pelvis.
  Clip dash = read_motion("bandai/dataset-1_dash_normal_001.bvh"), walk = read_motion("bandai/dataset-1_walk_normal_001.bvh");
  for (const auto& basis : {std::vector<const Clip*>{&dash}, std::vector<const Clip*>{&walk},
                            std::vector<const Clip*>{&walk, &dash}}) {
    Figure f = analyse_figure(basis);
    EXPECT_EQ(joint_name(walk, f.root), "Hips");
    EXPECT_EQ(f.up_axis, 1);
    ASSERT_EQ(f.legs.size(), 2u);
    for (const auto& l : f.legs) EXPECT_NE(joint_name(walk, l.hip).find("UpperLeg"), std::string::npos);
  }
  MetricsReport r = compare_motion(walk, {walk, dash});
  ASSERT_TRUE(r.reference);
  EXPECT_LT(r.reference->bone_drift_max, 15.0);  // the performers' bones differ by centimetres, not metres
  EXPECT_LT(r.clip.bone_drift_max, 15.0);
}

TEST(Metrics, ACapturedWalkHasPlantedFeetAndNoPenetration) {
  POSEMAP_REQUIRE_MOCAP();
  Clip walk = read_motion("cmu_mb/02_01.bvh");
  MetricsReport r = compare_motion(walk, {walk});
  ASSERT_TRUE(r.reference.has_value());
  const double cm = r.figure.cm_per_unit;
  // A walk: each foot is down for a good part of the gait cycle and barely
  // slides while down.
  for (double share : r.clip.contact_fraction) {
    EXPECT_GT(share, 0.25);
    EXPECT_LT(share, 0.9);
  }
  EXPECT_LT(r.clip.slide_mean * cm, 30.0);
  EXPECT_EQ(r.clip.penetration_max, 0.0);  // the floor is its own lowest foot point
  EXPECT_LT(r.clip.bone_drift_max, 1e-9);  // OFFSETs only: rigid bones
  EXPECT_LT(r.clip.root_turn_max, 10.0);
  // Against itself at the same frame time every figure agrees.
  EXPECT_DOUBLE_EQ(r.clip.joint_speed_p99, r.reference->joint_speed_p99);
  EXPECT_DOUBLE_EQ(r.clip.slide_mean, r.reference->slide_mean);
}

TEST(Metrics, ReferencesAreResampledToTheClipsFrameTime) {
  POSEMAP_REQUIRE_MOCAP();
  Clip walk = read_motion("cmu_mb/02_01.bvh");
  Clip slow = walk;  // every 4th frame: 30 Hz
  slow.frame_time = walk.frame_time * 4;
  FrameMatrix rows((walk.frame_count() + 3) / 4, walk.skeleton.channel_count);
  for (Eigen::Index i = 0; i < rows.rows(); ++i) rows.row(i) = walk.frames.row(4 * i);
  slow.frames = rows;
  MetricsReport r = compare_motion(slow, {walk});
  ASSERT_TRUE(r.reference.has_value());
  EXPECT_NEAR(r.reference->frame_time, slow.frame_time, 1e-12);
  EXPECT_NEAR(r.reference->frames, slow.frame_count(), 1);
  EXPECT_NEAR(r.clip.joint_speed_p99 / r.reference->joint_speed_p99, 1.0, 0.02);
  EXPECT_NEAR(r.clip.root_turn_max / r.reference->root_turn_max, 1.0, 0.05);
}

TEST(Metrics, EachReferenceStandsOnItsOwnFloor) {
  POSEMAP_REQUIRE_MOCAP();
  // CMU 01_14's floor is about 7 cm below 02_01's: pooled on the lower one,
  // 02_01's planted feet were not down (the pool's share fell to 0.04).
  Clip walk = read_motion("cmu_mb/02_01.bvh"), play = read_motion("cmu_mb/01_14.bvh");
  MetricsReport alone_walk = compare_motion(walk, {walk}), alone_play = compare_motion(walk, {play});
  MetricsReport both = compare_motion(walk, {play, walk});
  ASSERT_TRUE(both.reference && alone_walk.reference && alone_play.reference);
  ASSERT_EQ(both.reference_floors.size(), 2u);
  EXPECT_GT(both.reference_floors[1] - both.reference_floors[0], 0.05 * both.figure.leg_length);
  // The pool is the sum of its clips, each measured alone.
  EXPECT_EQ(both.reference->contact_frames, alone_walk.reference->contact_frames + alone_play.reference->contact_frames);
  EXPECT_GT(alone_walk.reference->contact_frames, walk.frame_count() * 9 / 10);
  // The clip keeps its own floor (02_01's, above the lowest reference's).
  EXPECT_DOUBLE_EQ(both.floor, alone_walk.floor);
  EXPECT_EQ(both.clip.contact_frames, alone_walk.clip.contact_frames);
  EXPECT_EQ(both.clip.penetration_max, 0.0);
  // One floor for all, when asked.
  MetricsOptions o;
  o.floor = both.reference_floors[0];
  MetricsReport one = compare_motion(walk, {play, walk}, o);
  EXPECT_LT(one.reference->contact_frames, both.reference->contact_frames);
}

TEST(Metrics, SlideAndPenetrationAreMeasured) {
  POSEMAP_REQUIRE_MOCAP();
  Clip walk = read_motion("bandai/dataset-1_walk_normal_001.bvh");
  Figure fig = analyse_figure({&walk});
  MetricsReport base = compare_motion(walk, {walk});
  // The body (root channel) drifts sideways at 40 cm/s and sinks by 5 cm:
  // planted feet now slide by about that much and go below the floor.
  Clip bad = walk;
  const Joint& root = bad.skeleton.joints[static_cast<size_t>(fig.root)];
  int side = -1, up = -1;
  for (size_t c = 0; c < root.channels.size(); ++c) {
    if (root.channels[c] == Channel::Xposition) side = root.first_channel + static_cast<int>(c);
    if (root.channels[c] == Channel::Yposition) up = root.first_channel + static_cast<int>(c);
  }
  ASSERT_GE(side, 0);
  ASSERT_GE(up, 0);
  for (int f = 0; f < bad.frame_count(); ++f) {
    bad.frames(f, side) += 40.0 * f * bad.frame_time;
    bad.frames(f, up) -= 5.0;
  }
  MetricsOptions o;
  o.floor = base.floor;
  MetricsReport r = compare_motion(bad, {walk}, o);
  EXPECT_NEAR(r.clip.penetration_max, 5.0, 1e-6);
  // Contacts are still found (the feet are low and slow enough) and slide.
  EXPECT_GT(r.clip.slide_mean, base.clip.slide_mean + 25.0);
  EXPECT_LT(r.clip.slide_mean, base.clip.slide_mean + 45.0);
}

// The column of a joint's channel; -1 when it has none.
int channel_column(const Clip& c, int joint, Channel ch) {
  const Joint& jt = c.skeleton.joints[static_cast<size_t>(joint)];
  for (size_t k = 0; k < jt.channels.size(); ++k)
    if (jt.channels[k] == ch) return jt.first_channel + static_cast<int>(k);
  return -1;
}

const char* const kQualityFigures[] = {"fastest_speed_p99", "fastest_speed_max", "pop_share", "straight_knee_share",
                                       "slide_height_mean", "slide_height_p95", "slide_height_speed_mean",
                                       "slide_height_speed_p95", "levitation_max", "root_travel", "root_travel_speed",
                                       "pops"};

TEST(MetricsQuality, ACapturedClipAgainstItselfHasEveryRatioOne) {
  POSEMAP_REQUIRE_MOCAP();
  for (const char* file : {"cmu_mb/02_01.bvh", "bandai/dataset-1_walk_normal_001.bvh", "cmu_mb/01_14.bvh"}) {
    SCOPED_TRACE(file);
    Clip c = read_motion(file);
    MetricsReport r = compare_motion(c, {c});
    ASSERT_TRUE(r.reference);
    nlohmann::json j = metrics_to_json(r);
    const auto& figs = j["figures"];
    for (const char* k : kQualityFigures) EXPECT_TRUE(figs.contains(k)) << k;
    for (const auto& [name, f] : figs.items()) {
      SCOPED_TRACE(name);
      ASSERT_TRUE(f.contains("ratio") || name == "contact_fraction");
      if (name == "contact_fraction") continue;
      if (f["ratio"].is_null()) {
        EXPECT_EQ(f["reference"].get<double>(), 0.0);
        EXPECT_EQ(f["value"].get<double>(), 0.0);
      } else {
        EXPECT_NEAR(f["ratio"].get<double>(), 1.0, 1e-9);
      }
    }
    const double cm = r.figure.cm_per_unit;
    // At most 0.1 % of the steps are over the 99.9th percentile (nearest rank).
    EXPECT_LE(r.clip.pop_share, 0.001);
    EXPECT_EQ(r.clip.pops, r.reference->pops);
    EXPECT_EQ(r.clip.steps, c.frame_count() - 1);
    EXPECT_DOUBLE_EQ(r.clip.pop_threshold, r.reference->pop_threshold);
    EXPECT_GE(r.clip.fastest_speed_max, r.clip.fastest_speed_p99);
    EXPECT_GE(r.clip.fastest_speed_p99, r.clip.joint_speed_p99);  // the fastest joint of each step
    EXPECT_GT(r.clip.root_travel_speed * cm, 20.0);
    std::string table = metrics_table(r);
    for (const char* label : {"fastest joint per step", "pops", "< 3 cm & 50 cm/s", "root travel", "knee"})
      EXPECT_NE(table.find(label), std::string::npos) << label << "\n" << table;
  }
  // Without references the clip's own threshold: the same share.
  Clip walk = read_motion("cmu_mb/01_14.bvh");
  MetricsReport alone = compare_motion(walk, {}), self = compare_motion(walk, {walk});
  EXPECT_EQ(alone.clip.pops, self.clip.pops);
  EXPECT_GT(alone.clip.pops, 0);  // 2338 steps: 2 over the 2336th smallest
  EXPECT_FALSE(metrics_to_json(alone)["figures"]["pops"].contains("ratio"));
}

TEST(MetricsQuality, AOneFramePopIsCounted) {
  POSEMAP_REQUIRE_MOCAP();
  for (const char* file : {"cmu_mb/02_01.bvh", "bandai/dataset-1_walk_normal_001.bvh"}) {
    SCOPED_TRACE(file);
    Clip walk = read_motion(file);
    Figure fig = analyse_figure({&walk});
    Clip bad = walk;
    // The left knee bends 40 degrees more for one frame.
    const int col = channel_column(bad, fig.legs[0].knee, Channel::Xrotation);
    ASSERT_GE(col, 0);
    bad.frames(bad.frame_count() / 2, col) += 40.0;
    MetricsReport r = compare_motion(bad, {walk});
    ASSERT_TRUE(r.reference);
    EXPECT_GE(r.clip.pops, 1);
    EXPECT_LE(r.clip.pops, 2 + r.reference->pops);  // the steps into and out of the popped frame
    EXPECT_GT(r.clip.fastest_speed_max, 1.5 * r.reference->fastest_speed_max);
    EXPECT_GT(r.clip.pop_share, r.reference->pop_share);
    std::printf("  %s: pops %d of %d (reference %d of %d), fastest max %.0f cm/s (reference %.0f), threshold %.0f cm/s\n",
                file, r.clip.pops, r.clip.steps, r.reference->pops, r.reference->steps,
                r.clip.fastest_speed_max * fig.cm_per_unit, r.reference->fastest_speed_max * fig.cm_per_unit,
                r.clip.pop_threshold * fig.cm_per_unit);
  }
}

TEST(MetricsQuality, ASkatingBodySlidesUnderBothRules) {
  POSEMAP_REQUIRE_MOCAP();
  for (const char* file : {"cmu_mb/02_01.bvh", "bandai/dataset-1_walk_normal_001.bvh"}) {
    SCOPED_TRACE(file);
    Clip walk = read_motion(file);
    Figure fig = analyse_figure({&walk});
    const double cm = fig.cm_per_unit;
    // The body drifts sideways (x) at 30 cm/s: planted feet skate by that much.
    Clip bad = walk;
    const int side = channel_column(bad, fig.root, Channel::Xposition);
    ASSERT_GE(side, 0);
    for (int f = 0; f < bad.frame_count(); ++f) bad.frames(f, side) += 30.0 / cm * f * bad.frame_time;
    MetricsReport r = compare_motion(bad, {walk});
    ASSERT_TRUE(r.reference);
    const MotionMetrics &m = r.clip, &ref = *r.reference;
    std::printf("  %s: slide (3 cm) %.1f cm/s (reference %.1f), (3 cm & 50 cm/s) %.1f (%.1f); p95 %.1f (%.1f), %.1f (%.1f)\n",
                file, m.slide_height_mean * cm, ref.slide_height_mean * cm, m.slide_height_speed_mean * cm,
                ref.slide_height_speed_mean * cm, m.slide_height_p95 * cm, ref.slide_height_p95 * cm,
                m.slide_height_speed_p95 * cm, ref.slide_height_speed_p95 * cm);
    // The drift is across the walk, so a foot already sliding forwards gains
    // less than 30 cm/s; and the 3 cm rule also takes feet lifting off and
    // landing (the captures' p95 is 49 to 94 cm/s), which the drift barely
    // changes.
    EXPECT_GT(m.slide_height_mean, 1.5 * ref.slide_height_mean);
    EXPECT_GT(m.slide_height_mean * cm, ref.slide_height_mean * cm + 12.0);
    EXPECT_GT(m.slide_height_speed_mean, 2.0 * ref.slide_height_speed_mean);
    EXPECT_GT(m.slide_height_speed_mean * cm, ref.slide_height_speed_mean * cm + 15.0);
    EXPECT_GT(m.slide_height_p95, ref.slide_height_p95);
    EXPECT_GT(m.slide_height_speed_p95, ref.slide_height_speed_p95);
    // The travel grows by the drift (sideways, on a walk forwards: less than the sum).
    EXPECT_GT(m.root_travel, ref.root_travel);
  }
}

TEST(MetricsQuality, AFloatingBodyLevitates) {
  POSEMAP_REQUIRE_MOCAP();
  // Bandai's walk and kick keep a foot within 5 cm of their floor throughout.
  // (Not CMU 02_01: its capture's floor rises about 5 cm along the walk, so
  // on one level floor its planted feet are over 5 cm up for 0.7 s anyway.)
  for (const char* file : {"bandai/dataset-1_walk_normal_001.bvh", "bandai/dataset-1_kick_normal_001.bvh"}) {
    SCOPED_TRACE(file);
    Clip walk = read_motion(file);
    Figure fig = analyse_figure({&walk});
    Clip bad = walk;
    // The body 20 cm up for 0.5 s in the middle of the clip.
    const int up = channel_column(bad, fig.root, Channel::Yposition);
    ASSERT_GE(up, 0);
    const int n = static_cast<int>(std::lround(0.5 / bad.frame_time)), first = bad.frame_count() / 3;
    for (int f = first; f < first + n; ++f) bad.frames(f, up) += 20.0 / fig.cm_per_unit;
    MetricsReport r = compare_motion(bad, {walk});
    ASSERT_TRUE(r.reference);
    EXPECT_GE(r.clip.levitation_max, 0.45);
    EXPECT_LE(r.clip.levitation_max, 0.5 + 1e-9);
    EXPECT_LT(r.reference->levitation_max, 0.1);  // a walk: a foot is always near the floor
    EXPECT_DOUBLE_EQ(r.floor, r.reference_floors[0]);
    std::printf("  %s: flight %.3f s (reference %.3f s)\n", file, r.clip.levitation_max, r.reference->levitation_max);
  }
}

TEST(MetricsQuality, RootTravelOfTwoReferencesIsTheirTotalOverTheirDuration) {
  POSEMAP_REQUIRE_MOCAP();
  Clip a = read_motion("bandai/dataset-1_walk_normal_001.bvh"), b = read_motion("bandai/dataset-1_kick_normal_001.bvh");
  MetricsReport ra = compare_motion(a, {a}), rb = compare_motion(a, {b}), both = compare_motion(a, {a, b});
  ASSERT_TRUE(ra.reference && rb.reference && both.reference);
  EXPECT_NEAR(both.reference->root_travel, ra.reference->root_travel + rb.reference->root_travel, 1e-9);
  const double duration = (a.frame_count() - 1 + b.frame_count() - 1) * a.frame_time;
  EXPECT_NEAR(both.reference->root_travel_speed, both.reference->root_travel / duration, 1e-9);
  // Flight: the longer of the two, not pooled.
  EXPECT_DOUBLE_EQ(both.reference->levitation_max, std::max(ra.reference->levitation_max, rb.reference->levitation_max));
  EXPECT_EQ(both.reference->steps, a.frame_count() - 1 + b.frame_count() - 1);
}

// The clip with its root turned by `deg` about Y (pre-multiplied onto the
// root's rotation, which has no rotating parent) and moved by `shift`.
Clip turned(const Clip& c, const Figure& fig, int frame, double deg, const Eigen::Vector3d& shift) {
  Clip out = c;
  const Joint& root = out.skeleton.joints[static_cast<size_t>(fig.root)];
  std::vector<int> axes, cols;
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (size_t k = 0; k < root.channels.size(); ++k) {
    const int col = root.first_channel + static_cast<int>(k);
    if (is_rotation(root.channels[k])) {
      axes.push_back(channel_axis(root.channels[k]));
      cols.push_back(col);
      r = r * Eigen::AngleAxisd(out.frames(frame, col) * M_PI / 180.0, Eigen::Vector3d::Unit(axes.back()));
    } else {
      out.frames(frame, col) += shift[channel_axis(root.channels[k])];
    }
  }
  EXPECT_EQ(axes.size(), 3u);
  const Eigen::Matrix3d r2 = Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitY()) * r;
  const Eigen::Vector3d e = r2.eulerAngles(axes[0], axes[1], axes[2]);
  for (int i = 0; i < 3; ++i) out.frames(frame, cols[static_cast<size_t>(i)]) = e[i] * 180.0 / M_PI;
  return out;
}

TEST(MetricsQuality, KeyPoseErrorIgnoresTravelAndHeading) {
  POSEMAP_REQUIRE_MOCAP();
  for (const char* file : {"cmu_mb/02_01.bvh", "bandai/dataset-1_walk_normal_001.bvh", "cmu_daz/02_03.bvh"}) {
    SCOPED_TRACE(file);
    Clip c = read_motion(file);
    Figure fig = analyse_figure({&c});
    const int f = c.frame_count() / 2, g = c.frame_count() / 4;
    EXPECT_EQ(key_pose_error(c, f, c, f, fig), 0.0);
    const double apart = key_pose_error(c, f, c, g, fig);
    EXPECT_GT(apart, 0.05 * fig.leg_length);
    for (double deg : {35.0, -120.0, 179.0}) {
      Clip t = turned(c, fig, g, deg, Eigen::Vector3d(3.0, 0.5, -7.0) * fig.leg_length);
      EXPECT_LT(key_pose_error(c, g, t, g, fig), 1e-9 * fig.leg_length) << deg;
      EXPECT_NEAR(key_pose_error(c, f, t, g, fig), apart, 1e-9 * fig.leg_length) << deg;
    }
    // A heading is the direction of the root's local Z axis on the ground.
    Eigen::Matrix3d yaw = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix();
    EXPECT_NEAR(root_heading(yaw, 1), 0.7, 1e-12);
    EXPECT_NEAR(root_heading(yaw * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(), 1), 0.7, 1e-9);
    EXPECT_THROW(key_pose_error(c, c.frame_count(), c, 0, fig), Error);
  }
}

TEST(LegIk, TwoBoneReachesWhatIsInReachAndKeepsTheBones) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int t = 0; t < 200; ++t) {
    Eigen::Vector3d hip(u(rng), u(rng), u(rng));
    Eigen::Vector3d knee = hip + Eigen::Vector3d(u(rng), -1.0, u(rng) * 0.3);
    Eigen::Vector3d ankle = knee + Eigen::Vector3d(u(rng) * 0.3, -1.0, u(rng));
    const double a = (knee - hip).norm(), b = (ankle - knee).norm();
    Eigen::Vector3d target = hip + Eigen::Vector3d(u(rng), u(rng) - 1.0, u(rng)) * (a + b) * 0.8;
    Eigen::Vector3d k2, a2;
    bool reach = two_bone_ik(hip, knee, ankle, target, Eigen::Vector3d::UnitZ(), k2, a2);
    double d = (target - hip).norm();
    EXPECT_EQ(reach, d >= std::abs(a - b) + 1e-6 * (a + b) && d <= (a + b) * (1 - 1e-6));
    EXPECT_NEAR((k2 - hip).norm(), a, 1e-9);
    EXPECT_NEAR((a2 - k2).norm(), b, 1e-9);
    if (reach) {
      EXPECT_LT((a2 - target).norm(), 1e-9);
      // The knee stays on its side of the hip-ankle line where it is bent by
      // more than the tenth of the leg that pulls it towards the pole.
      Eigen::Vector3d line = (target - hip).normalized();
      Eigen::Vector3d side0 = (knee - hip) - (knee - hip).dot(line) * line;
      Eigen::Vector3d side1 = (k2 - hip) - (k2 - hip).dot(line) * line;
      if (side0.norm() > 0.1 * (a + b) + 1e-9) {
        EXPECT_GT(side0.dot(side1), 0.0);
      }
    } else {
      EXPECT_LT(((a2 - hip).normalized() - (target - hip).normalized()).norm(), 1e-9);
    }
  }
}

// The body drifting forward (x) at 0.3 leg lengths per second and sunk (y)
// by `sink` leg lengths; false when the root lacks those position channels.
bool drift(Clip& clip, const Figure& fig, double sink) {
  const Joint& root = clip.skeleton.joints[static_cast<size_t>(fig.root)];
  int side = -1, up = -1;
  for (size_t c = 0; c < root.channels.size(); ++c) {
    if (root.channels[c] == Channel::Xposition) side = root.first_channel + static_cast<int>(c);
    if (root.channels[c] == Channel::Yposition) up = root.first_channel + static_cast<int>(c);
  }
  if (side < 0 || (sink != 0 && up < 0)) return false;
  for (int f = 0; f < clip.frame_count(); ++f) {
    clip.frames(f, side) += 0.3 * fig.leg_length * f * clip.frame_time;
    if (sink != 0) clip.frames(f, up) -= sink * fig.leg_length;
  }
  return true;
}

TEST(LegIk, FootLockStopsTheSlideAndClampsToTheFloorOnEveryRig) {
  POSEMAP_REQUIRE_MOCAP();
  for (const char* file : {"cmu_mb/02_01.bvh", "cmu_max/131_01.bvh", "cmu_daz/02_03.bvh",
                           "bandai/dataset-1_walk_normal_001.bvh", "misc/sprint.bvh"}) {
    SCOPED_TRACE(file);
    Clip walk = read_motion(file);
    Figure fig = analyse_figure({&walk});
    MetricsReport base = compare_motion(walk, {walk});
    // The body drifts forward at 0.3 leg lengths per second and sinks by
    // 5% of a leg: feet slide and go through the floor.
    Clip bad = walk;
    ASSERT_TRUE(drift(bad, fig, 0.05));
    Track t = make_track(bad, fig.root);
    // Contacts of the original (where the feet were planted).
    auto contact = detect_contacts(make_track(walk, fig.root), fig, base.floor);
    FootLockReport rep = apply_foot_lock(bad, fig, base.floor, contact);
    EXPECT_GT(rep.locked_frames, 0);
    MetricsOptions o;
    o.floor = base.floor;
    MetricsReport after = compare_motion(bad, {walk}, o);
    EXPECT_LE(after.clip.penetration_max, 1e-6 * fig.leg_length);
    EXPECT_LT(after.clip.bone_drift_max, 1e-6 * fig.leg_length);  // rotations only: bones keep their lengths
    // Slide while in contact back to at most 1.5 × the capture's.
    EXPECT_LE(after.clip.slide_mean, 1.5 * base.clip.slide_mean + 1e-9)
        << "slide " << after.clip.slide_mean * fig.cm_per_unit << " cm/s vs captured "
        << base.clip.slide_mean * fig.cm_per_unit;
  }
}

TEST(LegIk, AFlickerInAContactDoesNotMakeTheFootJump) {
  // As above, the body drifting at 0.3 leg lengths per second, and every
  // contact longer than 20 frames broken for 2 frames in its middle: the
  // foot must not catch up the first half's slide in a frame or two.  The
  // ankle is never faster than the drifting clip's fastest ankle plus the
  // blends' catch-up rate of one leg length per second.
  POSEMAP_REQUIRE_MOCAP();
  for (const char* file : {"cmu_mb/02_01.bvh", "bandai/dataset-1_walk_normal_001.bvh"}) {
    SCOPED_TRACE(file);
    Clip walk = read_motion(file);
    Figure fig = analyse_figure({&walk});
    MetricsReport base = compare_motion(walk, {walk});
    Clip bad = walk;
    ASSERT_TRUE(drift(bad, fig, 0.0));
    auto contact = detect_contacts(make_track(walk, fig.root), fig, base.floor);
    int flickers = 0;
    for (auto& c : contact)
      for (size_t f = 0; f < c.size();) {
        if (!c[f]) { ++f; continue; }
        size_t e = f;
        while (e < c.size() && c[e]) ++e;
        if (e - f > 20) c[(f + e) / 2] = c[(f + e) / 2 + 1] = false, ++flickers;
        f = e;
      }
    ASSERT_GT(flickers, 0);
    auto fastest_ankle = [&](const Clip& clip, size_t leg) {
      const Track t = make_track(clip, fig.root);
      const auto a = static_cast<size_t>(fig.legs[leg].ankle);
      double v = 0;
      for (size_t f = 1; f < t.position.size(); ++f) v = std::max(v, (t.position[f][a] - t.position[f - 1][a]).norm());
      return v / clip.frame_time;
    };
    std::vector<double> before;
    for (size_t l = 0; l < fig.legs.size(); ++l) before.push_back(fastest_ankle(bad, l));
    apply_foot_lock(bad, fig, base.floor, contact);
    for (size_t l = 0; l < fig.legs.size(); ++l)
      EXPECT_LE(fastest_ankle(bad, l), before[l] + 1.1 * fig.leg_length) << "leg " << l;
  }
}

// Pinned frames (a synthesis's keys) keep their pose exactly, and the lock
// still holds the feet elsewhere: the drifting walk's slide falls by half.
TEST(LegIk, FootLockLeavesPinnedFramesAsTheyAre) {
  POSEMAP_REQUIRE_MOCAP();
  Clip walk = read_motion("cmu_mb/02_01.bvh");
  Figure fig = analyse_figure({&walk});
  MetricsReport base = compare_motion(walk, {walk});
  Clip bad = walk;
  ASSERT_TRUE(drift(bad, fig, 0.0));
  const Clip before = bad;
  auto contact = detect_contacts(make_track(walk, fig.root), fig, base.floor);
  FootLockOptions o;
  o.clamp = false;
  const int F = bad.frame_count();
  o.pinned = {F / 5, F / 2, F / 2 + 3, 4 * F / 5};
  FootLockReport rep = apply_foot_lock(bad, fig, base.floor, contact, o);
  for (int p : o.pinned) {
    EXPECT_EQ(rep.frame_change[static_cast<size_t>(p)], 0.0) << "frame " << p;
    EXPECT_EQ((bad.frames.row(p) - before.frames.row(p)).cwiseAbs().maxCoeff(), 0.0) << "frame " << p;
  }
  EXPECT_GT(rep.locked_frames, 0);
  Clip free = before;
  FootLockOptions none = o;
  none.pinned.clear();
  apply_foot_lock(free, fig, base.floor, contact, none);
  const double drifting = compare_motion(before, {walk}).clip.slide_mean, pinned = compare_motion(bad, {walk}).clip.slide_mean,
               unpinned = compare_motion(free, {walk}).clip.slide_mean;
  std::printf("slide: drifting %.3f, locked %.3f, locked with 4 pinned frames %.3f\n", drifting, unpinned, pinned);
  EXPECT_LT(pinned, 0.8 * drifting);
}

}  // namespace
}  // namespace posemap::motion
