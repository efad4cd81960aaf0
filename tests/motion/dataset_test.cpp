#include "motion/dataset.h"

#include <gtest/gtest.h>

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
  std::string e = error_of({mb, max});
  EXPECT_NE(e.find("'LeftHip'"), std::string::npos) << e;  // mb has LeftUpLeg where max has LeftHip
  EXPECT_NE(e.find("131_01"), std::string::npos) << e;

  Clip c = mb;
  c.name = "moved";
  c.skeleton.joints[4].offset.x() += 1.0;
  e = error_of({mb, c});
  EXPECT_NE(e.find("OFFSET"), std::string::npos) << e;
  EXPECT_NE(e.find(mb.skeleton.joints[4].name), std::string::npos) << e;

  c = mb;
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

}  // namespace
}  // namespace posemap::motion
