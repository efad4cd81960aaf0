// The shared skeleton types: channel names and kinds, joint lookup, and the
// BVH rotation convention (channels composed in the listed order).
#include "motion/skeleton.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>

namespace posemap::motion {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d axis_rotation(int axis, double degrees) {
  return Eigen::AngleAxisd(degrees * kDeg, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

TEST(Skeleton, ChannelNamesKindsAndAxes) {
  EXPECT_EQ(channel_name(Channel::Xposition), "Xposition");
  EXPECT_EQ(channel_name(Channel::Zrotation), "Zrotation");
  EXPECT_TRUE(is_position(Channel::Yposition));
  EXPECT_FALSE(is_rotation(Channel::Yposition));
  EXPECT_TRUE(is_rotation(Channel::Xrotation));
  EXPECT_FALSE(is_position(Channel::Xrotation));
  EXPECT_EQ(channel_axis(Channel::Xposition), 0);
  EXPECT_EQ(channel_axis(Channel::Yrotation), 1);
  EXPECT_EQ(channel_axis(Channel::Zrotation), 2);
}

TEST(Skeleton, FindsJointsByExactName) {
  Skeleton s;
  s.joints.push_back({"Hips", -1, {}, {}, 0, false});
  s.joints.push_back({"LeftUpLeg", 0, {}, {}, 0, false});
  s.joints.push_back({"LeftUpLeg_end", 1, {}, {}, 0, true});
  EXPECT_EQ(s.find("Hips"), 0);
  EXPECT_EQ(s.find("LeftUpLeg"), 1);
  EXPECT_EQ(s.find("LeftUpLeg_end"), 2);
  EXPECT_EQ(s.find("leftupleg"), -1);
  EXPECT_EQ(s.find(""), -1);
  EXPECT_EQ(s.root(), 0);
}

// Channels Z, Y, X give R = Rz · Ry · Rx; another order composes in its own
// order; position channels in between are skipped; values are degrees.
TEST(Skeleton, JointRotationComposesChannelsInFileOrder) {
  Joint zyx{"a", -1, {}, {Channel::Xposition, Channel::Zrotation, Channel::Yrotation, Channel::Xrotation}, 2, false};
  double frame[] = {99, 99, 123.0, 30.0, -40.0, 75.0};
  Eigen::Matrix3d expected = axis_rotation(2, 30.0) * axis_rotation(1, -40.0) * axis_rotation(0, 75.0);
  EXPECT_TRUE(joint_rotation(zyx, frame).isApprox(expected, 1e-14));

  Joint xzy{"b", -1, {}, {Channel::Xrotation, Channel::Zrotation, Channel::Yrotation}, 0, false};
  double f2[] = {30.0, -40.0, 75.0};
  Eigen::Matrix3d e2 = axis_rotation(0, 30.0) * axis_rotation(2, -40.0) * axis_rotation(1, 75.0);
  EXPECT_TRUE(joint_rotation(xzy, f2).isApprox(e2, 1e-14));
  // The orders are not interchangeable: a wrong composition would be caught.
  EXPECT_FALSE(joint_rotation(xzy, f2).isApprox(expected, 1e-3));

  Joint none{"c", -1, {}, {Channel::Xposition, Channel::Yposition, Channel::Zposition}, 0, false};
  double f3[] = {1, 2, 3};
  EXPECT_TRUE(joint_rotation(none, f3).isIdentity(0.0));
}

}  // namespace
}  // namespace posemap::motion
