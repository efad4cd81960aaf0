// Forward kinematics on hand-made skeletons, checked against matrices written
// out by hand: T(offset or position) · R with R composed in channel order.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

Eigen::Matrix3d axis(int a, double degrees) {
  return Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, Eigen::Vector3d::Unit(a)).toRotationMatrix();
}

TEST(Fk, RotationIsComposedInChannelOrder) {
  // The same three angles in every order give R = R1 · R2 · R3 for the listed axes.
  const int orders[6][3] = {{2, 1, 0}, {2, 0, 1}, {0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}};
  const char* names = "XYZ";
  for (const auto& o : orders) {
    std::string text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3";
    for (int a : o) text += fmt::format(" {}rotation", names[a]);
    text += "\nEnd Site\n{\nOFFSET 1 2 3\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n30 -50 70\n";
    Clip clip = parse_bvh(text, "order.bvh");
    Eigen::Matrix3d want = axis(o[0], 30) * axis(o[1], -50) * axis(o[2], 70);
    WorldPose pose;
    forward_kinematics(clip.skeleton, clip.frames.row(0).data(), pose);
    SCOPED_TRACE(text);
    EXPECT_LE((pose.rotation[0] - want).norm(), 1e-12);
    EXPECT_LE((pose.position[1] - want * Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
  }
}

const char* kChain =
    "HIERARCHY\nROOT hips\n{\n OFFSET 0 10 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    " JOINT knee\n {\n  OFFSET 0 -4 0\n  CHANNELS 4 Xposition Yposition Zposition Xrotation\n"
    "  End Site\n  {\n   OFFSET 0 -5 0\n  }\n }\n}\n"
    "MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 90 0 0 0 -4 0 90\n";

TEST(Fk, ChainWithPositionChannelsOnANonRootJoint) {
  Clip add = parse_bvh(kChain, "chain.bvh", BvhReadOptions{PositionReading::Add});
  Clip rep = parse_bvh(kChain, "chain.bvh", BvhReadOptions{PositionReading::Replace});
  const double* f = add.frames.row(0).data();
  Eigen::Matrix3d r0 = axis(2, 90);
  Eigen::Matrix3d r1 = r0 * axis(0, 90);
  // Add: root at OFFSET + (1,2,3); the knee's translation is OFFSET + channels = (0,-8,0).
  WorldPose pa;
  forward_kinematics(add.skeleton, f, pa);
  Eigen::Vector3d root_a(1, 12, 3);
  EXPECT_LE((pa.position[0] - root_a).norm(), 1e-12);
  EXPECT_LE((pa.position[1] - (root_a + r0 * Eigen::Vector3d(0, -8, 0))).norm(), 1e-12);
  EXPECT_LE((pa.position[2] - (pa.position[1] + r1 * Eigen::Vector3d(0, -5, 0))).norm(), 1e-12);
  // Replace: the channel values are the translations.
  WorldPose pr;
  forward_kinematics(rep.skeleton, f, pr);
  Eigen::Vector3d root_r(1, 2, 3);
  EXPECT_LE((pr.position[0] - root_r).norm(), 1e-12);
  EXPECT_LE((pr.position[1] - (root_r + r0 * Eigen::Vector3d(0, -4, 0))).norm(), 1e-12);
  EXPECT_LE((pr.position[2] - (pr.position[1] + r1 * Eigen::Vector3d(0, -5, 0))).norm(), 1e-12);
  // This clip repeats the knee OFFSET in its channels: detection says Replace.
  EXPECT_EQ(parse_bvh(kChain, "chain.bvh").skeleton.position_reading, PositionReading::Replace);
}

TEST(Fk, PartialPositionChannelsKeepTheOtherOffsetAxes) {
  const char* text =
      "HIERARCHY\nROOT r\n{\n OFFSET 5 6 7\n CHANNELS 1 Yposition\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.1\n2\n";
  WorldPose p;
  Clip add = parse_bvh(text, "p.bvh", BvhReadOptions{PositionReading::Add});
  forward_kinematics(add.skeleton, add.frames.row(0).data(), p);
  EXPECT_EQ(p.position[0], Eigen::Vector3d(5, 8, 7));
  Clip rep = parse_bvh(text, "p.bvh", BvhReadOptions{PositionReading::Replace});
  forward_kinematics(rep.skeleton, rep.frames.row(0).data(), p);
  EXPECT_EQ(p.position[0], Eigen::Vector3d(5, 2, 7));
}

TEST(Fk, SkeletonSizeIsTheLargestRestDistance) {
  Clip clip = parse_bvh(kChain, "chain.bvh");
  // Rest pose: hips (0,10,0), knee (0,6,0), end (0,1,0).
  EXPECT_DOUBLE_EQ(skeleton_size(clip.skeleton), 9.0);
}

TEST(Fk, BonesKeepTheirLengthInEveryFrame) {
  POSEMAP_REQUIRE_MOCAP();
  // Rotations never stretch a bone: on real clips every joint without position
  // channels stays at |OFFSET| from its parent (Replace on Bandai: at the
  // channel values' length, which repeat the OFFSET).
  for (const char* file : {"cmu_max/131_01.bvh", "cmu_daz/02_03.bvh", "bandai/dataset-1_kick_normal_001.bvh"}) {
    SCOPED_TRACE(file);
    Clip clip = read_bvh(testing::mocap_dir() / file);
    auto world = world_positions(clip);
    double tol = 1e-4 * skeleton_size(clip.skeleton), worst = 0;
    for (size_t j = 0; j < clip.skeleton.joints.size(); ++j) {
      const Joint& joint = clip.skeleton.joints[j];
      if (joint.parent < 0 || joint.name == "Hips") continue;  // Bandai's Hips carries the moving root
      for (const auto& frame : world)
        worst = std::max(worst, std::abs((frame[j] - frame[static_cast<size_t>(joint.parent)]).norm() -
                                         joint.offset.norm()));
    }
    EXPECT_LE(worst, tol);
  }
}

}  // namespace
}  // namespace posemap::motion
