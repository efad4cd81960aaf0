#include "motion/dataset.h"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <string>

#include "base/error.h"
#include "motion/bvh.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

std::string error_of(const std::vector<Clip>& clips, const DatasetOptions& opt = {}) {
  try {
    build_dataset(clips, opt);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

Clip load(const char* rel) { return read_bvh(testing::mocap_dir() / rel); }

TEST(Dataset, StacksClipsWithSegmentsSubsamplingAndTposeDrop) {
  POSEMAP_REQUIRE_MOCAP();
  Clip a = load("cmu_mb/02_01.bvh");  // frame 0 is a T-pose
  Clip b = a;  // one subject's clips share a skeleton; a trimmed copy stands in for a second
  b.name = "second";
  b.frames = a.frames.bottomRows(200);
  ASSERT_TRUE(first_frame_is_tpose(a));
  DatasetOptions opt;
  opt.every = 4;
  opt.selections = {std::nullopt, ClipSelection{10, 110}};
  Dataset d = build_dataset({a, b}, opt);
  ASSERT_EQ(d.segments.size(), 2u);
  // a: 344 frames, T-pose dropped -> 343, every 4th -> 86 rows from frame 1.
  EXPECT_EQ(d.segments[0].rows, (343 + 3) / 4);
  EXPECT_EQ(d.segments[0].source_first_frame, 1);
  EXPECT_EQ(d.segments[0].step, 4);
  EXPECT_EQ(d.segments[0].name, "02_01");
  EXPECT_EQ(d.segments[1].first_row, d.segments[0].rows);
  EXPECT_EQ(d.segments[1].rows, 25);  // frames 10..109 every 4th
  EXPECT_EQ(d.rows(), d.segments[0].rows + 25);
  EXPECT_NEAR(d.frame_time, a.frame_time * 4, 1e-12);
  // Rows are the clip frames they claim to be.
  EXPECT_TRUE(d.frames.row(0).isApprox(a.frames.row(1)));
  EXPECT_TRUE(d.frames.row(2).isApprox(a.frames.row(9)));
  // b has no T-pose: its frame 10 (after none dropped) heads its segment.
  EXPECT_FALSE(first_frame_is_tpose(b));
  EXPECT_EQ(d.segments[1].source_first_frame, 10);
  EXPECT_TRUE(d.frames.row(d.segments[1].first_row).isApprox(b.frames.row(10)));
  EXPECT_TRUE(d.frames.row(d.rows() - 1).isApprox(b.frames.row(10 + 24 * 4)));

  DatasetOptions keep;
  keep.drop_tpose = false;
  Dataset k = build_dataset({a}, keep);
  EXPECT_EQ(k.rows(), 344);
  EXPECT_EQ(k.segments[0].source_first_frame, 0);
}

TEST(Dataset, MismatchNamesTheFirstDifference) {
  POSEMAP_REQUIRE_MOCAP();
  Clip mb = load("cmu_mb/02_01.bvh");
  Clip max = load("cmu_max/131_01.bvh");
  // Same tree, other names (matched by place), but max's arms turn in
  // another order: refused at the first arm joint.
  std::string e = error_of({mb, max});
  EXPECT_NE(e.find("joint 'LeftShoulder' has channels [Zrotation Xrotation Yrotation] instead of "
                   "[Zrotation Yrotation Xrotation]"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("131_01"), std::string::npos) << e;

  Clip c = mb;
  std::swap(c.skeleton.joints[3].channels[0], c.skeleton.joints[3].channels[1]);
  e = error_of({mb, c});
  EXPECT_NE(e.find("channels"), std::string::npos) << e;

  c = mb;
  c.skeleton.joints[5].parent = 2;
  e = error_of({mb, c});
  EXPECT_NE(e.find("parent"), std::string::npos) << e;

  c = mb;
  c.frame_time *= 2;
  e = error_of({mb, c});
  EXPECT_NE(e.find("frame time"), std::string::npos) << e;
}

double root_travel(const Clip& c) {
  // Hips X/Z position channels: the planar path length.
  double d = 0;
  for (int f = 1; f < c.frame_count(); ++f)
    d += std::hypot(c.frames(f, 0) - c.frames(f - 1, 0), c.frames(f, 2) - c.frames(f - 1, 2));
  return d;
}

TEST(Dataset, ClipsOfOtherPerformersAreRetargetedToTheFirst) {
  POSEMAP_REQUIRE_MOCAP();
  Clip a = load("cmu_mb/02_01.bvh");  // subject 2
  Clip b = load("cmu_mb/12_01.bvh");  // subject 12: other bone lengths
  ASSERT_FALSE(a.skeleton.joints[3].offset.isApprox(b.skeleton.joints[3].offset));
  Dataset d = build_dataset({a, b});
  ASSERT_EQ(d.notes.size(), 1u);
  const std::string& note = d.notes[0];
  EXPECT_NE(note.find("clip 1 '12_01'"), std::string::npos) << note;
  EXPECT_NE(note.find("retargeted to the skeleton of clip 0 '02_01'"), std::string::npos) << note;
  EXPECT_NE(note.find("OFFSETs differ"), std::string::npos) << note;
  EXPECT_NE(note.find("translations scaled by"), std::string::npos) << note;
  for (size_t j = 0; j < a.skeleton.joints.size(); ++j) EXPECT_EQ(d.skeleton.joints[j].offset, a.skeleton.joints[j].offset);
  // Rotations kept exactly; the root's travel scaled by the leg ratio.
  const Segment& s1 = d.segments[1];
  const int src = s1.source_first_frame;
  for (int c = 3; c < b.skeleton.channel_count; ++c)
    EXPECT_EQ(d.frames(s1.first_row + 5, c), b.frames(src + 5, c)) << "channel " << c;
  JointMatch match;
  ASSERT_EQ(match_skeleton(a.skeleton, b.skeleton, {}, match), "");
  RetargetReport rep;
  Clip rb = retarget_clip(b, a.skeleton, match, &rep);
  EXPECT_EQ(d.frames.row(s1.first_row + 5), rb.frames.row(src + 5));
  EXPECT_GT(std::abs(rep.scale - 1.0), 0.01);
  EXPECT_NEAR(root_travel(rb), rep.scale * root_travel(b), 1e-9 * root_travel(b));
  EXPECT_NE(note.find(fmt::format("{:.4f}", rep.scale)), std::string::npos) << note;
  // The retargeted subject stands as tall as the reference does in its own clip.
  EXPECT_NEAR(leg_length(a.skeleton, rb.frames), leg_length(a.skeleton, a.frames),
              0.05 * leg_length(a.skeleton, a.frames));

  // An OFFSET changed by hand is named.
  Clip c = a;
  c.name = "moved";
  c.skeleton.joints[4].offset.x() += 1.0;
  d = build_dataset({a, c});
  ASSERT_EQ(d.notes.size(), 1u);
  EXPECT_NE(d.notes[0].find("1 OFFSETs differ (largest: '" + a.skeleton.joints[4].name + "'"), std::string::npos)
      << d.notes[0];
  // The same clips need nothing.
  EXPECT_TRUE(build_dataset({a, a}).notes.empty());
}

TEST(Dataset, ARootFarFromAStillTopJointIsNotAGiant) {
  POSEMAP_REQUIRE_MOCAP();
  // Bandai: joint_Root stays at the origin, Hips carries the travel; in
  // walk_old the walk starts 4.5 m from the origin.  Counting joint_Root in
  // the body made that distance the "leg" and scaled the clip by 24.6.  One
  // performer: the same leg, no scaling.
  Clip walk = load("bandai/dataset-1_walk_normal_001.bvh"), old = load("bandai/dataset-1_walk_old_001.bvh");
  const double leg_walk = leg_length(walk.skeleton, walk.frames), leg_old = leg_length(old.skeleton, old.frames);
  EXPECT_GT(leg_walk, 70.0);  // centimetres: hip height of an adult
  EXPECT_LT(leg_walk, 100.0);
  EXPECT_NEAR(leg_old / leg_walk, 1.0, 0.03);
  JointMatch match;
  ASSERT_EQ(match_skeleton(walk.skeleton, old.skeleton, {}, match), "");
  RetargetReport rep;
  retarget_clip(old, walk.skeleton, match, &rep);
  EXPECT_NEAR(rep.scale, 1.0, 0.03);
}

TEST(Dataset, RenamedJointsMatchByPlaceOrByTheJointMap) {
  POSEMAP_REQUIRE_MOCAP();
  Clip a = load("cmu_mb/02_01.bvh");
  Clip c = a;
  c.name = "renamed";
  const int finger = a.skeleton.find("LeftHandIndex1");
  ASSERT_GE(finger, 0);
  c.skeleton.joints[static_cast<size_t>(finger)].name = "LFingers";
  Dataset d = build_dataset({a, c});
  ASSERT_EQ(d.notes.size(), 1u);
  EXPECT_NE(d.notes[0].find("matched by their place in the tree and channels: LFingers → LeftHandIndex1"),
            std::string::npos)
      << d.notes[0];
  EXPECT_EQ(d.frames.bottomRows(5), c.frames.bottomRows(5));  // nothing else changes

  // A joint map renames explicitly; one that points elsewhere is refused.
  DatasetOptions o;
  o.joint_map = {{"LFingers", "LeftHandIndex1"}};
  d = build_dataset({a, c}, o);
  ASSERT_EQ(d.notes.size(), 1u);
  EXPECT_NE(d.notes[0].find("renamed by the joint map: LFingers → LeftHandIndex1"), std::string::npos) << d.notes[0];
  o.joint_map = {{"LFingers", "Head"}};
  std::string e = error_of({a, c}, o);
  EXPECT_NE(e.find("renames 'LFingers' to 'Head', which the reference skeleton already matched to another joint"),
            std::string::npos)
      << e;
  o.joint_map = {{"LFingers", "Nose"}};
  e = error_of({a, c}, o);
  EXPECT_NE(e.find("renames 'LFingers' to 'Nose', which the reference skeleton lacks"), std::string::npos) << e;

  // A reference skeleton given explicitly: every clip is matched to it.
  o = {};
  o.reference = c.skeleton;
  o.reference_name = "ref.bvh";
  d = build_dataset({a}, o);
  ASSERT_EQ(d.notes.size(), 1u);
  EXPECT_NE(d.notes[0].find("retargeted to the reference skeleton (ref.bvh)"), std::string::npos) << d.notes[0];
  EXPECT_EQ(d.skeleton.joints[static_cast<size_t>(finger)].name, "LFingers");
}

TEST(Dataset, BadOptionsAreErrors) {
  POSEMAP_REQUIRE_MOCAP();
  Clip a = load("bandai/dataset-1_dash_normal_001.bvh");  // 20 frames
  DatasetOptions opt;
  opt.selections = {ClipSelection{5, 40}};
  EXPECT_NE(error_of({a}, opt).find("5:40"), std::string::npos);
  opt.selections = {ClipSelection{7, 7}};
  EXPECT_FALSE(error_of({a}, opt).empty());
  opt.selections = {ClipSelection{0, 5}, ClipSelection{0, 5}};
  EXPECT_FALSE(error_of({a}, opt).empty());
  DatasetOptions bad;
  bad.every = 0;
  EXPECT_NE(error_of({a}, bad).find("every"), std::string::npos);
  EXPECT_FALSE(error_of({}).empty());
}

// One frame-range syntax for every command: A:B, either side empty,
// negatives from the end (Python's slices).
TEST(Dataset, FrameRangesParseAndResolveAlike) {
  const auto range = [](const char* text, int count) { return resolve_frame_range(parse_frame_range(text), count, "x"); };
  EXPECT_EQ(range("0:10", 100), std::make_pair(0, 10));
  EXPECT_EQ(range("5:", 100), std::make_pair(5, 100));
  EXPECT_EQ(range(":20", 100), std::make_pair(0, 20));
  EXPECT_EQ(range(":", 100), std::make_pair(0, 100));
  EXPECT_EQ(range("-10:", 100), std::make_pair(90, 100));
  EXPECT_EQ(range("0:-1", 100), std::make_pair(0, 99));
  EXPECT_EQ(range("-30:-10", 100), std::make_pair(70, 90));
  for (const char* bad : {"10", "1:2:3", "a:5", "0:5x", "0:1e3"}) EXPECT_THROW(parse_frame_range(bad), Error) << bad;
  for (const char* empty : {"10:10", "20:10", "0:101", "-101:", "100:"}) {
    try {
      range(empty, 100);
      ADD_FAILURE() << empty << " resolved";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("outside its 100 frames"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace posemap::motion
