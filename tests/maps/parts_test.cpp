// Body-part assignment on every shared rig and on hand-made skeletons.
#include "maps/parts.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "base/error.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

namespace posemap::maps {
namespace {

namespace fs = std::filesystem;

int part_of(const motion::Skeleton& s, const Parts& p, const std::string& name) {
  int j = s.find(name);
  EXPECT_GE(j, 0) << "no joint " << name;
  return j < 0 ? -1 : p.part_of_joint[static_cast<size_t>(j)];
}

// Rest-pose centroid of a part's joints.
Eigen::Vector3d centroid(const motion::Skeleton& s, const Parts& p, int part) {
  std::vector<double> zeros(static_cast<size_t>(s.channel_count), 0.0);
  motion::Skeleton rest = s;
  rest.position_reading = motion::PositionReading::Add;
  motion::WorldPose pose;
  motion::forward_kinematics(rest, zeros.data(), pose);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int j : p.joints[static_cast<size_t>(part)]) c += pose.position[static_cast<size_t>(j)];
  return c / static_cast<double>(p.joints[static_cast<size_t>(part)].size());
}

TEST(Parts, EverySharedRigHasFiveNonEmptyMirroredParts) {
  POSEMAP_REQUIRE_MOCAP();
  int rigs = 0;
  for (const auto& entry : fs::recursive_directory_iterator(testing::mocap_dir())) {
    if (entry.path().extension() != ".bvh") continue;
    SCOPED_TRACE(entry.path().string());
    motion::Clip clip = motion::read_bvh(entry.path());
    Parts parts = assign_parts(clip.skeleton);
    ASSERT_EQ(parts.part_of_joint.size(), clip.skeleton.joints.size());
    for (int p = 0; p < kPartCount; ++p) EXPECT_FALSE(parts.joints[p].empty()) << part_key(p);
    EXPECT_TRUE(parts.warnings.empty());
    // End Sites follow their joint.
    for (size_t j = 0; j < clip.skeleton.joints.size(); ++j)
      if (clip.skeleton.joints[j].end_site) {
        EXPECT_EQ(parts.part_of_joint[j],
                  parts.part_of_joint[static_cast<size_t>(clip.skeleton.joints[j].parent)]);
      }
    // Left and right limbs sit on opposite sides of the body in the rest pose,
    // and legs and arms agree on which side is left.
    Eigen::Vector3d legs = centroid(clip.skeleton, parts, kLeftLeg) - centroid(clip.skeleton, parts, kRightLeg);
    Eigen::Vector3d arms = centroid(clip.skeleton, parts, kLeftArm) - centroid(clip.skeleton, parts, kRightArm);
    EXPECT_GT(legs.norm(), 1e-3);
    EXPECT_GT(arms.dot(legs), 0.0);
    // Legs are below arms (Y is up in every shared rig).
    EXPECT_LT(centroid(clip.skeleton, parts, kLeftLeg).y(), centroid(clip.skeleton, parts, kLeftArm).y());
    ++rigs;
  }
  EXPECT_GE(rigs, 16);
}

TEST(Parts, NamesOfEachRigLandInTheRightPart) {
  POSEMAP_REQUIRE_MOCAP();
  const std::map<std::string, std::map<std::string, int>> expected = {
      {"cmu_mb/02_01.bvh",
       {{"LHipJoint", kLeftLeg}, {"RightToeBase", kRightLeg}, {"LowerBack", kBody},
        {"LeftShoulder", kLeftArm}, {"RThumb", kRightArm}, {"LeftHandIndex1", kLeftArm},
        {"Head", kBody}, {"Hips", kBody}}},
      {"cmu_max/131_01.bvh",
       {{"LeftHip", kLeftLeg}, {"RightAnkle", kRightLeg}, {"lowerback", kBody},
        {"LeftCollar", kLeftArm}, {"rhand", kRightArm}, {"LFingers", kLeftArm},
        {"lowerneck", kBody}}},
      {"cmu_daz/02_03.bvh",
       {{"lButtock", kLeftLeg}, {"rShin", kRightLeg}, {"rShldr", kRightArm},
        {"lForeArm", kLeftArm}, {"leftEye", kBody}, {"abdomen", kBody}}},
      {"bandai/dataset-1_walk_normal_001.bvh",
       {{"joint_Root", kBody}, {"Hips", kBody}, {"UpperLeg_L", kLeftLeg}, {"Toes_R", kRightLeg},
        {"Shoulder_L", kLeftArm}, {"Hand_R", kRightArm}, {"Head", kBody}}},
      {"misc/sprint.bvh",
       {{"LeftLowLeg", kLeftLeg}, {"RightFoot", kRightLeg}, {"LeftCollar", kLeftArm},
        {"RightLowArm", kRightArm}, {"Chest", kBody}}},
  };
  for (const auto& [file, names] : expected) {
    SCOPED_TRACE(file);
    motion::Clip clip = motion::read_bvh(testing::mocap_dir() / file);
    Parts parts = assign_parts(clip.skeleton);
    for (const auto& [name, part] : names) EXPECT_EQ(part_of(clip.skeleton, parts, name), part) << name;
  }
}

motion::Skeleton small_skeleton() {
  motion::Clip clip = motion::parse_bvh(
      "HIERARCHY\nROOT pelvis\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT thigh_l\n {\n  OFFSET 1 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n"
      " JOINT thigh_r\n {\n  OFFSET -1 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n"
      " JOINT spine\n {\n  OFFSET 0 1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT upperarm_l\n  {\n   OFFSET 1 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   JOINT Hand\n   {\n    OFFSET 1 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n     OFFSET 1 0 0\n    }\n   }\n  }\n"
      "  JOINT upperarm_r\n  {\n   OFFSET -1 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET -1 0 0\n   }\n  }\n }\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n",
      "small.bvh");
  return clip.skeleton;
}

TEST(Parts, LowerCaseSuffixesAndInheritance) {
  motion::Skeleton s = small_skeleton();
  Parts parts = assign_parts(s);
  EXPECT_EQ(part_of(s, parts, "thigh_l"), kLeftLeg);
  EXPECT_EQ(part_of(s, parts, "thigh_r"), kRightLeg);
  EXPECT_EQ(part_of(s, parts, "upperarm_l"), kLeftArm);
  EXPECT_EQ(part_of(s, parts, "Hand"), kLeftArm);  // no side of its own: follows its parent
  EXPECT_EQ(part_of(s, parts, "spine"), kBody);
  EXPECT_EQ(part_of(s, parts, "Hand_end"), kLeftArm);
}

TEST(Parts, JsonOverrideAndItsErrors) {
  motion::Skeleton s = small_skeleton();
  Parts parts = parts_from_json(s, nlohmann::json::parse(R"({"body": ["Hand"]})"), "p.json");
  EXPECT_EQ(part_of(s, parts, "Hand"), kBody);
  EXPECT_EQ(part_of(s, parts, "Hand_end"), kBody);  // the End Site follows
  EXPECT_EQ(part_of(s, parts, "upperarm_l"), kLeftArm);  // unlisted: automatic
  // Round trip through parts_to_json.
  Parts again = parts_from_json(s, parts_to_json(parts, s), "again.json");
  EXPECT_EQ(again.part_of_joint, parts.part_of_joint);

  auto message = [&](const char* text) {
    try {
      parts_from_json(s, nlohmann::json::parse(text), "p.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"body": ["Hand"], "left_arm": ["Hand"]})").find("assigned twice"), std::string::npos);
  EXPECT_NE(message(R"({"body": ["Nose"]})").find("no joint named 'Nose'"), std::string::npos);
  EXPECT_NE(message(R"({"tail": []})").find("unknown key 'tail'"), std::string::npos);
  EXPECT_NE(message(R"({"body": "Hand"})").find("must be an array"), std::string::npos);
  EXPECT_NE(message(R"([1, 2])").find("p.json"), std::string::npos);
}

}  // namespace
}  // namespace posemap::maps
