// The joints poses are compared by: the pelvis's subtree (or a given
// joint's), End Sites left out, at normalised positions.
#include <gtest/gtest.h>

#include "motion/bvh.h"
#include "motion/compared_joints.h"
#include "motion/fk_runtime.h"

namespace posemap::motion {
namespace {

// A root that only carries the world position, above hips with two legs.
Clip two_legs() {
  const char* text =
      "HIERARCHY\nROOT top\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
      "JOINT hips\n{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
      "JOINT left\n{\nOFFSET 2 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 -5 0\n}\n}\n"
      "JOINT right\n{\nOFFSET -2 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 -5 0\n}\n}\n"
      "}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n7 1 3 0 35 0 10 0 0 -20 0 0\n";
  return parse_bvh(text, "legs.bvh");
}

int index_of(const Skeleton& s, const std::string& name) {
  for (size_t j = 0; j < s.joints.size(); ++j)
    if (s.joints[j].name == name) return static_cast<int>(j);
  return -1;
}

TEST(ComparedJoints, ThePelvisSubtreeWithoutEndSites) {
  const Clip clip = two_legs();
  const Skeleton& s = clip.skeleton;
  ComparedJoints joints(s);
  EXPECT_EQ(joints.joints(), (std::vector<int>{index_of(s, "hips"), index_of(s, "left"), index_of(s, "right")}));
  ComparedJoints all(s, -1);
  EXPECT_EQ(all.joints(), (std::vector<int>{index_of(s, "top"), index_of(s, "hips"), index_of(s, "left"),
                                            index_of(s, "right")}));
  ComparedJoints leg(s, index_of(s, "left"));
  EXPECT_EQ(leg.joints(), (std::vector<int>{index_of(s, "left")}));
}

TEST(ComparedJoints, PositionsAreTheNormalisedOnesOfTheSelectedJoints) {
  const Clip clip = two_legs();
  const Skeleton& s = clip.skeleton;
  const Eigen::MatrixX3d want = normalized_positions(s, clip.frames.row(0).data(), false);
  ComparedJoints joints(s);
  Eigen::MatrixX3d got;
  joints.positions(clip.frames.row(0).data(), got);
  ASSERT_EQ(got.rows(), 3);
  for (int i = 0; i < joints.count(); ++i) EXPECT_EQ(got.row(i), want.row(joints.joints()[static_cast<size_t>(i)]));
  EXPECT_LT(got.row(0).norm(), 1e-12);  // the pelvis at the origin
  EXPECT_GT(got.row(1).norm(), 1.0);
}

}  // namespace
}  // namespace posemap::motion
