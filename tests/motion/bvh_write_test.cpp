// Writing BVH: a written file reads back to the same numbers and the same
// world positions, with names, offsets, channel lists and orders kept.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "base/error.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

void expect_same_skeleton(const Skeleton& a, const Skeleton& b) {
  ASSERT_EQ(a.joints.size(), b.joints.size());
  EXPECT_EQ(a.channel_count, b.channel_count);
  for (size_t i = 0; i < a.joints.size(); ++i) {
    const Joint& x = a.joints[i];
    const Joint& y = b.joints[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent);
    EXPECT_EQ(x.end_site, y.end_site);
    EXPECT_EQ(x.channels, y.channels) << x.name;
    EXPECT_EQ(x.first_channel, y.first_channel);
    EXPECT_LE((x.offset - y.offset).norm(), 1e-9 * (1 + x.offset.norm()));
  }
}

TEST(BvhWrite, RoundTripOnEverySharedFile) {
  POSEMAP_REQUIRE_MOCAP();
  int files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(testing::mocap_dir())) {
    if (entry.path().extension() != ".bvh") continue;
    ++files;
    SCOPED_TRACE(entry.path().string());
    Clip a = read_bvh(entry.path());
    Clip b = parse_bvh(format_bvh(a), "written.bvh");
    expect_same_skeleton(a.skeleton, b.skeleton);
    EXPECT_EQ(a.skeleton.position_reading, b.skeleton.position_reading);
    EXPECT_NEAR(a.frame_time, b.frame_time, 1e-12);
    ASSERT_EQ(a.frame_count(), b.frame_count());
    EXPECT_LE((a.frames - b.frames).cwiseAbs().maxCoeff(), 1e-6);
    auto wa = world_positions(a), wb = world_positions(b);
    double tol = 1e-6 * skeleton_size(a.skeleton), worst = 0;
    for (size_t f = 0; f < wa.size(); ++f)
      for (size_t j = 0; j < wa[f].size(); ++j) worst = std::max(worst, (wa[f][j] - wb[f][j]).norm());
    EXPECT_LE(worst, tol);
  }
  EXPECT_EQ(files, 16);
}

TEST(BvhWrite, KeepsOddNamesMultipleRootsAndEmptyChannelLists) {
  const char* text =
      "HIERARCHY\nROOT mixamorig:Hips\n{\n OFFSET 0 1 0\n CHANNELS 3 Xposition Zrotation Xrotation\n"
      " JOINT Left Leg\n {\n  OFFSET 1 0 0\n  CHANNELS 0\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\n"
      "ROOT Prop\n{\n OFFSET 5 0 0\n CHANNELS 1 Yrotation\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.04166667\n1 2 3 4\n-1e-7 0.1 0.2 0.3\n";
  Clip a = parse_bvh(text, "odd.bvh");
  ASSERT_EQ(a.skeleton.joints.size(), 4u);
  EXPECT_EQ(a.skeleton.joints[3].parent, -1);
  std::string written = format_bvh(a);
  Clip b = parse_bvh(written, "written.bvh");
  expect_same_skeleton(a.skeleton, b.skeleton);
  EXPECT_EQ(a.frames, b.frames);  // shortest round-trip text: exact
  EXPECT_DOUBLE_EQ(b.frame_time, 0.04166667);
  // Writing a written file changes nothing.
  EXPECT_EQ(format_bvh(b), written);
}

TEST(BvhWrite, WriteFileIsAtomicAndReadable) {
  auto dir = std::filesystem::temp_directory_path() / "posemap_bvh_write_test";
  std::filesystem::create_directories(dir);
  Clip a = parse_bvh(
      "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\nEnd Site\n{\nOFFSET 0 2 0\n}\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.5\n90\n",
      "a.bvh");
  write_bvh(dir / "a.bvh", a);
  Clip b = read_bvh(dir / "a.bvh");
  EXPECT_EQ(b.name, "a");
  auto w = world_positions(b);
  EXPECT_NEAR(w[0][1].x(), -2.0, 1e-12);  // Z rotation by 90 degrees turns +Y into -X
  EXPECT_THROW(write_bvh(dir / "missing_dir" / "x.bvh", a), Error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace posemap::motion
