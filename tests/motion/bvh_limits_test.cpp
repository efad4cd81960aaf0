// Limits of the BVH reader that keep hostile files from reaching training
// (issue 14): a huge joint name is refused and cut in the message,
// and 1e308 names its frame and column (5,000 siblings: cli_outputs_test).
#include <gtest/gtest.h>

#include <string>

#include "base/error.h"
#include "motion/bvh.h"

namespace posemap::motion {
namespace {

std::string error_of(const std::string& text) {
  try {
    parse_bvh(text, "bad.bvh");
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

std::string one_joint(const std::string& name, const std::string& frame) {
  return "HIERARCHY\nROOT " + name +
         "\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\n"
         "MOTION\nFrames: 1\nFrame Time: 0.1\n" + frame + "\n";
}

TEST(BvhLimits, AHugeJointNameIsRefusedAndCutInTheMessage) {
  const std::string e = error_of(one_joint(std::string(5'000'000, 'A'), "0 0 0"));
  EXPECT_NE(e.find("bad.bvh:2"), std::string::npos) << e.substr(0, 300);
  EXPECT_NE(e.find("5000000 characters"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), 300u);
  // A long but sane name still reads.
  EXPECT_EQ(parse_bvh(one_joint(std::string(150, 'B'), "0 0 0"), "ok.bvh").skeleton.joints.size(), 2u);
}

TEST(BvhLimits, AnAbsurdValueNamesItsFrameAndColumn) {
  const std::string e = error_of(one_joint("Hips", "0 1e308 0"));
  EXPECT_NE(e.find("frame 0, value 2 (Hips Xrotation)"), std::string::npos) << e;
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;
  EXPECT_EQ(parse_bvh(one_joint("Hips", "0 -3600 12.5"), "ok.bvh").frame_count(), 1);
}

}  // namespace
}  // namespace posemap::motion
