#include "motion/samples.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "base/atomic_file.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "motion/fk.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

int joint_count(const Skeleton& s) {
  return static_cast<int>(std::count_if(s.joints.begin(), s.joints.end(), [](const Joint& j) { return !j.end_site; }));
}

Eigen::Vector3d at(const std::vector<std::vector<Eigen::Vector3d>>& w, const Clip& c, int f, const char* joint) {
  return w[static_cast<size_t>(f)][static_cast<size_t>(c.skeleton.find(joint))];
}

TEST(Samples, ThreeClipsOnThePapersSkeleton) {
  auto clips = sample_clips();
  ASSERT_EQ(clips.size(), 3u);
  EXPECT_EQ(clips[0].name, "walk");
  EXPECT_EQ(clips[1].name, "jump_down");
  EXPECT_EQ(clips[2].name, "climb_ladder");
  for (const Clip& c : clips) {
    EXPECT_EQ(c.skeleton.channel_count, 57) << c.name;
    EXPECT_EQ(joint_count(c.skeleton), 18) << c.name;
    EXPECT_EQ(c.frames.cols(), 57);
    double seconds = c.frame_count() * c.frame_time;
    EXPECT_GE(seconds, 2.0) << c.name;
    EXPECT_LE(seconds, 4.0) << c.name;
    EXPECT_NEAR(c.frame_time, 1.0 / 30.0, 1e-12);
    EXPECT_TRUE(c.frames.allFinite());
    // Angles within ±180° and continuous: no wrapped or flipped channels (a
    // wrap or a switch to the other Euler solution shows as a step of 180° or
    // more).  Near the ZXY gimbal lock (a thigh or arm raised through 90° of
    // flexion) the Euler angles legitimately move fast, so the joints' own
    // rotations are checked separately: none turns by more than 45° between
    // frames (1350°/s).
    EXPECT_LE(c.frames.rightCols(54).cwiseAbs().maxCoeff(), 180.0) << c.name;
    WorldPose prev, cur;
    forward_kinematics(c.skeleton, c.frames.row(0).data(), prev);
    for (int f = 1; f < c.frame_count(); ++f) {
      EXPECT_LT((c.frames.row(f).rightCols(54) - c.frames.row(f - 1).rightCols(54)).cwiseAbs().maxCoeff(), 150.0)
          << c.name << " frame " << f;
      forward_kinematics(c.skeleton, c.frames.row(f).data(), cur);
      for (size_t k = 0; k < c.skeleton.joints.size(); ++k) {
        int parent = c.skeleton.joints[k].parent;
        auto local = [&](const WorldPose& w) -> Eigen::Matrix3d {
          return parent < 0 ? w.rotation[k] : Eigen::Matrix3d(w.rotation[static_cast<size_t>(parent)].transpose() * w.rotation[k]);
        };
        double turn = Eigen::AngleAxisd(Eigen::Matrix3d(local(prev).transpose() * local(cur))).angle() * 180.0 / M_PI;
        EXPECT_LT(turn, 45.0) << c.name << " frame " << f << " joint " << c.skeleton.joints[k].name;
      }
      prev = cur;
    }
  }
  // One skeleton: the three make one dataset, as the paper trains on them.
  Dataset d = build_dataset(clips);
  EXPECT_EQ(d.segments.size(), 3u);
  EXPECT_FALSE(first_frame_is_tpose(clips[0]));
}

TEST(Samples, WalkAdvancesWithAlternatingPlantedFeet) {
  Clip c = sample_walk();
  auto w = world_positions(c);
  int n = c.frame_count();
  double advance = at(w, c, n - 1, "Hips").z() - at(w, c, 0, "Hips").z();
  EXPECT_GT(advance, 250.0);  // about 1 m/s for 3.3 s
  // A foot is planted when it is near the ground and not moving; count the
  // changes of which foot is the planted one.
  int switches = 0, last = -1, both_up = 0;
  double max_slide = 0;
  for (int f = 1; f < n; ++f) {
    bool planted[2];
    for (int s = 0; s < 2; ++s) {
      const char* foot = s == 0 ? "LeftFoot" : "RightFoot";
      Eigen::Vector3d a = at(w, c, f, foot), b = at(w, c, f - 1, foot);
      planted[s] = a.y() < 9.0 && (a - b).norm() < 0.5;
      if (planted[s]) max_slide = std::max(max_slide, (a - b).norm());
    }
    if (!planted[0] && !planted[1]) ++both_up;
    if (planted[0] != planted[1]) {
      int who = planted[0] ? 0 : 1;
      if (last >= 0 && who != last) ++switches;
      last = who;
    }
  }
  EXPECT_GE(switches, 4);  // 3 cycles: left, right, left, ...
  EXPECT_LE(both_up, n / 3);
  // Toes never go through the floor.
  for (int f = 0; f < n; ++f)
    for (const char* toe : {"LeftFoot_end", "RightFoot_end"}) EXPECT_GT(at(w, c, f, toe).y(), -1.5) << f;
  // Arms swing opposite to the legs: when the left foot is ahead, the left
  // hand is behind the right hand.
  int opposite = 0, frames = 0;
  for (int f = 0; f < n; ++f) {
    double legs = at(w, c, f, "LeftFoot").z() - at(w, c, f, "RightFoot").z();
    double arms = at(w, c, f, "LeftHand").z() - at(w, c, f, "RightHand").z();
    if (std::abs(legs) < 20) continue;
    ++frames;
    if (legs * arms < 0) ++opposite;
  }
  EXPECT_GT(opposite, frames * 9 / 10);
}

TEST(Samples, JumpDropsALedgeHeight) {
  Clip c = sample_jump_down();
  auto w = world_positions(c);
  int n = c.frame_count();
  double start = at(w, c, 0, "Hips").y(), end = at(w, c, n - 1, "Hips").y();
  EXPECT_NEAR(start - end, 60.0, 8.0);
  // Crouch before the leap: the root dips below its standing height while
  // the feet are still on the ledge, and rises above it in the air.
  double lowest_on_ledge = start, highest = start;
  int takeoff = -1;
  for (int f = 0; f < n; ++f) {
    double foot = std::min(at(w, c, f, "LeftFoot").y(), at(w, c, f, "RightFoot").y());
    double hips = at(w, c, f, "Hips").y();
    if (takeoff < 0 && foot > 60.0 + 8.0 + 10.0) takeoff = f;
    if (takeoff < 0) lowest_on_ledge = std::min(lowest_on_ledge, hips);
    highest = std::max(highest, hips);
  }
  ASSERT_GT(takeoff, 0);
  EXPECT_LT(lowest_on_ledge, start - 15.0);
  EXPECT_GT(highest, start + 5.0);
  // Lands ahead of the ledge edge and squats.
  EXPECT_GT(at(w, c, n - 1, "Hips").z(), 60.0);
  double lowest_after = end;
  for (int f = takeoff; f < n; ++f) lowest_after = std::min(lowest_after, at(w, c, f, "Hips").y());
  EXPECT_LT(lowest_after, end - 20.0);
}

TEST(Samples, ClimbRisesHandOverHand) {
  Clip c = sample_climb_ladder();
  auto w = world_positions(c);
  int n = c.frame_count();
  EXPECT_GT(at(w, c, n - 1, "Hips").y() - at(w, c, 0, "Hips").y(), 90.0);
  // Hands above the shoulders at the end of each reach, and the two hands
  // take turns being the higher one.
  int changes = 0;
  bool left_higher = at(w, c, 0, "LeftHand").y() > at(w, c, 0, "RightHand").y();
  for (int f = 1; f < n; ++f) {
    bool lh = at(w, c, f, "LeftHand").y() > at(w, c, f, "RightHand").y() + 5.0;
    bool rh = at(w, c, f, "RightHand").y() > at(w, c, f, "LeftHand").y() + 5.0;
    if ((lh && !left_higher) || (rh && left_higher)) {
      ++changes;
      left_higher = lh;
    }
  }
  EXPECT_GE(changes, 3);
  // The body never drops while climbing.
  for (int f = 1; f < n; ++f) EXPECT_GE(at(w, c, f, "Hips").y(), at(w, c, f - 1, "Hips").y() - 0.5) << f;
}

TEST(Samples, AreDeterministic) {
  auto a = sample_clips(), b = sample_clips();
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(format_bvh(a[i]), format_bvh(b[i]));
}

TEST(Samples, CommittedFilesEqualTheGenerator) {
  auto clips = sample_clips();
  auto names = sample_file_names();
  for (size_t i = 0; i < clips.size(); ++i) {
    auto path = testing::source_dir() / "samples" / names[i];
    ASSERT_TRUE(std::filesystem::is_regular_file(path)) << path << " is missing; run posemap samples -o samples";
    EXPECT_TRUE(read_file(path) == format_bvh(clips[i]))
        << path << " differs from the generator; regenerate with: posemap samples -o samples";
    // And the files read back to the generator's numbers.
    Clip back = read_bvh(path);
    EXPECT_LT((back.frames - clips[i].frames).cwiseAbs().maxCoeff(), 1e-9);
  }
  int generated = -1;
  auto loaded = load_samples(testing::source_dir() / "samples", &generated);
  EXPECT_EQ(generated, 0);
  EXPECT_EQ(loaded.size(), 3u);
  auto fresh = load_samples({}, &generated);
  EXPECT_EQ(generated, 3);
}

TEST(Samples, BothEncodingsDecodeTheSamplesExactly) {
  Dataset d = build_dataset(sample_clips());
  for (EncodingKind kind : {EncodingKind::Paper, EncodingKind::Continuous}) {
    Encoding enc = Encoding::fit(kind, d);
    if (kind == EncodingKind::Paper) {
      EXPECT_LE(enc.feature_count(), 57);
    }
    Eigen::MatrixXd y = enc.encode(d);
    double worst = 0;
    for (size_t s = 0; s < d.segments.size(); ++s) {
      const Segment& seg = d.segments[s];
      Clip a, b;
      a.skeleton = b.skeleton = d.skeleton;
      a.frames = d.frames.middleRows(seg.first_row, seg.rows);
      b.frames = enc.decode(y.middleRows(seg.first_row, seg.rows), enc.root_start(d, static_cast<int>(s)));
      auto wa = world_positions(a), wb = world_positions(b);
      for (size_t f = 0; f < wa.size(); ++f)
        for (size_t j = 0; j < wa[f].size(); ++j) worst = std::max(worst, (wa[f][j] - wb[f][j]).norm());
    }
    EXPECT_LE(worst, 1e-6 * skeleton_size(d.skeleton)) << encoding_name(kind);
  }
}

}  // namespace
}  // namespace posemap::motion
