// Pose filmstrips (maps/filmstrip.h): the figure fills its cell, also on a
// rig with a static joint above the motion root (Bandai's joint_Root at the
// world origin, which used to frame the floor and shrink the figure).
#include "maps/filmstrip.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "motion/bvh.h"
#include "motion/metrics.h"
#include "motion/samples.h"
#include "test_support.h"

namespace posemap::maps {
namespace {

// Rows of the first cell holding a pixel of a part's colour.
int figure_height(const Image& img, int cell_h) {
  int top = img.height(), bottom = -1;
  for (int y = 0; y < std::min(img.height(), cell_h + 8); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const Rgb c = img.get(x, y);
      for (int part = 0; part < kPartCount; ++part)
        if (c.r == part_colour(part).r && c.g == part_colour(part).g && c.b == part_colour(part).b) {
          top = std::min(top, y);
          bottom = std::max(bottom, y);
        }
    }
  return bottom < 0 ? 0 : bottom - top + 1;
}

int first_pose_height(const motion::Clip& clip) {
  const motion::Figure fig = motion::analyse_figure({&clip});
  FilmstripOptions o;
  o.cell = 200;
  o.columns = 1;
  const Image img = render_poses(clip.skeleton, clip.frames.topRows(1), assign_parts(clip.skeleton), fig, o);
  return figure_height(img, o.cell);
}

TEST(Filmstrip, TheFigureFillsItsCell) {
  const motion::Clip walk = motion::sample_clips().front();
  EXPECT_GT(first_pose_height(walk), 120);  // of 200 - margins - label
}

TEST(Filmstrip, AStaticJointAboveTheRootDoesNotShrinkTheFigure) {
  POSEMAP_REQUIRE_MOCAP();
  const motion::Clip clip = motion::read_bvh(testing::mocap_dir() / "bandai" / "dataset-1_walk_normal_001.bvh");
  ASSERT_GT(clip.skeleton.joints.size(), 2u);
  EXPECT_EQ(clip.skeleton.joints[0].parent, -1);
  EXPECT_GT(first_pose_height(clip), 120);
}

}  // namespace
}  // namespace posemap::maps
