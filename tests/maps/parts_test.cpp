// Body-part assignment on every shared rig and on hand-made skeletons.
#include "maps/parts.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "base/error.h"
#include "model/pose_model.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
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


// The evidence of a clip: its frames and its motion root as the encoding finds it.
struct ClipEvidence {
  motion::Clip clip;
  int root = -1;
  PartsEvidence evidence() const { return {root, &clip.frames}; }
};
ClipEvidence clip_evidence(const fs::path& path) {
  ClipEvidence c{motion::read_bvh(path)};
  motion::DatasetOptions o;
  o.drop_tpose = false;
  c.root = motion::Encoding::fit(motion::EncodingKind::Continuous, motion::build_dataset({c.clip}, o)).motion_root();
  return c;
}

TEST(Parts, JointsAboveTheMotionRootAndStaticOnesBelongToNoPart) {
  POSEMAP_REQUIRE_MOCAP();
  // Bandai: joint_Root stays at the world origin above the moving Hips.
  ClipEvidence b = clip_evidence(testing::mocap_dir() / "bandai" / "dataset-1_walk_normal_001.bvh");
  const motion::Skeleton& s = b.clip.skeleton;
  ASSERT_EQ(s.joints[static_cast<size_t>(b.root)].name, "Hips");
  EXPECT_EQ(part_of(s, assign_parts(s), "joint_Root"), kBody);  // names alone: body
  Parts parts = assign_parts(s, b.evidence());
  EXPECT_EQ(part_of(s, parts, "joint_Root"), kNoPart);
  EXPECT_EQ(part_of(s, parts, "Hips"), kBody);
  EXPECT_EQ(part_of(s, parts, "Spine"), kBody);
  EXPECT_EQ(part_of(s, parts, "UpperLeg_L"), kLeftLeg);  // fixed on the pelvis, but the pelvis tilts
  ASSERT_FALSE(parts.excluded.empty());
  EXPECT_EQ(parts.excluded.front(), s.find("joint_Root"));
  EXPECT_NE(parts.exclusion_reasons.front().find("not below the motion root 'Hips'"), std::string::npos);
  for (int p = 0; p < kPartCount; ++p) EXPECT_FALSE(parts.joints[p].empty()) << part_key(p);
  // The listing names it, and reading the listing back keeps it out.
  nlohmann::json j = parts_to_json(parts, s);
  ASSERT_EQ(j["excluded"].size(), 1u);
  EXPECT_EQ(j["excluded"][0], "joint_Root");
  Parts again = parts_from_json(s, j, "again.json");  // no evidence: the file says it
  EXPECT_EQ(again.part_of_joint, parts.part_of_joint);

  // CMU: the zero-length LHipJoint and RHipJoint sit on the root in every frame.
  ClipEvidence c = clip_evidence(testing::mocap_dir() / "cmu_mb" / "02_01.bvh");
  Parts cp = assign_parts(c.clip.skeleton, c.evidence());
  EXPECT_EQ(part_of(c.clip.skeleton, cp, "LHipJoint"), kNoPart);
  EXPECT_EQ(part_of(c.clip.skeleton, cp, "Hips"), kBody);
  EXPECT_EQ(part_of(c.clip.skeleton, cp, "LeftUpLeg"), kLeftLeg);
  EXPECT_EQ(part_of(c.clip.skeleton, cp, "LowerBack"), kNoPart);
  EXPECT_EQ(part_of(c.clip.skeleton, cp, "Spine"), kBody);
  for (int p = 0; p < kPartCount; ++p) EXPECT_FALSE(cp.joints[p].empty()) << part_key(p);
}

TEST(Parts, AModelsPartsUseItsPosesAsEvidenceInEitherEncoding) {
  POSEMAP_REQUIRE_MOCAP();
  motion::DatasetOptions o;
  o.every = 8;
  motion::Dataset d =
      motion::build_dataset({motion::read_bvh(testing::mocap_dir() / "bandai" / "dataset-1_walk_normal_001.bvh")}, o);
  gp::TrainOptions t;
  t.optimizer_options.max_iterations = 3;
  gp::SgplvmOptions so;
  so.warn = [](const std::string&) {};
  for (auto kind : {motion::EncodingKind::Paper, motion::EncodingKind::Continuous}) {
    model::PoseModel m = model::train_pose_model(d, kind, so, t).model;
    Parts p = model_parts(m);
    EXPECT_EQ(part_of(m.skeleton(), p, "joint_Root"), kNoPart) << motion::encoding_name(kind);
    EXPECT_EQ(part_of(m.skeleton(), p, "Hips"), kBody) << motion::encoding_name(kind);
  }
}

TEST(Parts, AFileExcludesJointsExplicitly) {
  POSEMAP_REQUIRE_MOCAP();
  motion::Clip clip = motion::read_bvh(testing::mocap_dir() / "bandai" / "dataset-1_walk_normal_001.bvh");
  const motion::Skeleton& s = clip.skeleton;
  Parts parts = parts_from_json(s, nlohmann::json::parse(R"({"excluded": ["joint_Root", "Head"]})"), "p.json");
  EXPECT_EQ(part_of(s, parts, "joint_Root"), kNoPart);
  EXPECT_EQ(part_of(s, parts, "Head"), kNoPart);
  EXPECT_EQ(part_of(s, parts, "Neck"), kBody);
  // Head's End Site follows it.
  for (size_t i = 0; i < s.joints.size(); ++i)
    if (s.joints[i].end_site && s.joints[static_cast<size_t>(s.joints[i].parent)].name == "Head") {
      EXPECT_EQ(parts.part_of_joint[i], kNoPart);
    }
  for (int k : parts.joints[kBody]) EXPECT_NE(k, s.find("joint_Root"));
  EXPECT_EQ(parts.exclusion_reasons.front(), "excluded by p.json");
  // Excluded and assigned at once is an error naming both.
  try {
    parts_from_json(s, nlohmann::json::parse(R"({"excluded": ["Head"], "body": ["Head"]})"), "p.json");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'Head' is assigned twice"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace posemap::maps
