// posemap export IN.bvh -o OUT.glb (issue 27, exports): the file is a valid
// GLB, and the joint world positions a viewer computes from its nodes, skin
// and animation are those of posemap's own FK of the BVH, frame by frame.
#include "base/atomic_file.h"
#include "cli_runner.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <stdlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace posemap::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::run;
using testing::shq;

std::uint32_t u32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

// The GLB's JSON and binary chunks, checked as the spec lays them out.
struct Glb {
  json doc;
  std::string bin;
  explicit Glb(const std::string& file) {
    EXPECT_EQ(u32(file, 0), 0x46546C67u);  // "glTF"
    EXPECT_EQ(u32(file, 4), 2u);
    EXPECT_EQ(u32(file, 8), file.size());
    const std::uint32_t jl = u32(file, 12);
    EXPECT_EQ(u32(file, 16), 0x4E4F534Au);
    EXPECT_EQ(jl % 4, 0u);
    doc = json::parse(file.substr(20, jl));
    const std::size_t b = 20 + jl;
    EXPECT_EQ(u32(file, b + 4), 0x004E4942u);
    bin = file.substr(b + 8, u32(file, b));
    EXPECT_EQ(doc["buffers"][0]["byteLength"], bin.size());
  }
  // Accessor `a` as floats (components in order).
  std::vector<float> floats(int a) const {
    const json& acc = doc["accessors"][static_cast<std::size_t>(a)];
    EXPECT_EQ(acc["componentType"], 5126);
    const json& view = doc["bufferViews"][acc["bufferView"].get<std::size_t>()];
    const std::size_t n = acc["count"].get<std::size_t>() *
                          std::map<std::string, std::size_t>{{"SCALAR", 1}, {"VEC3", 3}, {"VEC4", 4}, {"MAT4", 16}}.at(acc["type"]);
    EXPECT_LE(n * 4, view["byteLength"].get<std::size_t>());
    std::vector<float> out(n);
    std::memcpy(out.data(), bin.data() + view["byteOffset"].get<std::size_t>(), n * 4);
    return out;
  }
};

// World positions per frame from the file alone: node TRS, overridden by the
// animation's channels at each keyframe, composed down the node tree.
std::vector<std::vector<Eigen::Vector3d>> glb_world_positions(const Glb& g, std::size_t joints) {
  const json& nodes = g.doc["nodes"];
  const json& anim = g.doc["animations"][0];
  const std::size_t frames = g.doc["accessors"][anim["samplers"][0]["input"].get<std::size_t>()]["count"];
  std::vector<std::vector<Eigen::Quaterniond>> rot(joints);
  std::vector<std::vector<Eigen::Vector3d>> tra(joints);
  for (std::size_t j = 0; j < joints; ++j) {
    const json& n = nodes[j];
    const auto& r = n["rotation"];
    rot[j].assign(frames, Eigen::Quaterniond(r[3].get<double>(), r[0].get<double>(), r[1].get<double>(), r[2].get<double>()));
    tra[j].assign(frames, Eigen::Vector3d(n["translation"][0], n["translation"][1], n["translation"][2]));
  }
  for (const json& c : anim["channels"]) {
    const std::size_t node = c["target"]["node"];
    const std::vector<float> v = g.floats(anim["samplers"][c["sampler"].get<std::size_t>()]["output"]);
    for (std::size_t f = 0; f < frames; ++f) {
      if (c["target"]["path"] == "rotation") rot[node][f] = Eigen::Quaterniond(v[4 * f + 3], v[4 * f], v[4 * f + 1], v[4 * f + 2]).normalized();
      else tra[node][f] = Eigen::Vector3d(v[3 * f], v[3 * f + 1], v[3 * f + 2]);
    }
  }
  std::vector<int> parent(joints, -1);
  for (std::size_t j = 0; j < joints; ++j)
    if (nodes[j].contains("children"))
      for (const auto& ch : nodes[j]["children"]) parent[ch.get<std::size_t>()] = static_cast<int>(j);
  std::vector<std::vector<Eigen::Vector3d>> out(frames, std::vector<Eigen::Vector3d>(joints));
  for (std::size_t f = 0; f < frames; ++f) {
    std::vector<Eigen::Isometry3d> world(joints);
    for (std::size_t j = 0; j < joints; ++j) {  // parents come first (depth-first order)
      Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
      local.translate(tra[j][f]);
      local.rotate(rot[j][f]);
      world[j] = parent[j] < 0 ? local : world[static_cast<std::size_t>(parent[j])] * local;
      out[f][j] = world[j].translation();
    }
  }
  return out;
}

void expect_matches_fk(const fs::path& bvh) {
  char tmpl[] = "/tmp/posemap-glb-XXXXXX";
  const fs::path dir = ::mkdtemp(tmpl);
  const fs::path glb = dir / "out.glb";
  const auto r = run("export " + shq(bvh.string()) + " -o " + shq(glb.string()));
  ASSERT_EQ(r.code, 0) << r.output;
  const motion::Clip clip = motion::read_bvh(bvh);
  const Glb g(read_file(glb));
  const std::size_t J = clip.skeleton.joints.size();
  // Every joint a node and a skin joint; the bone mesh skinned to them.
  EXPECT_EQ(g.doc["skins"][0]["joints"].size(), J);
  const json& prim = g.doc["meshes"][0]["primitives"][0];
  EXPECT_GT(g.doc["accessors"][prim["attributes"]["POSITION"].get<std::size_t>()]["count"].get<int>(), 0);
  EXPECT_TRUE(g.doc["accessors"][prim["attributes"]["POSITION"].get<std::size_t>()].contains("min"));
  const auto fk = motion::world_positions(clip);
  const auto mine = glb_world_positions(g, J);
  ASSERT_EQ(mine.size(), fk.size());
  const double size = motion::skeleton_size(clip.skeleton);
  double worst = 0;
  for (std::size_t f = 0; f < fk.size(); ++f)
    for (std::size_t j = 0; j < J; ++j) worst = std::max(worst, (mine[f][j] - fk[f][j]).norm());
  // Single-precision floats in the file: within 1e-5 of the figure's size.
  EXPECT_LT(worst, 1e-5 * size) << bvh << ": worst joint distance " << worst << " (skeleton size " << size << ")";
  // The inverse bind matrices undo the rest pose's world transforms.
  const std::vector<float> ibm = g.floats(g.doc["skins"][0]["inverseBindMatrices"]);
  std::vector<double> zeros(static_cast<std::size_t>(clip.skeleton.channel_count), 0.0);
  motion::WorldPose rest;
  motion::forward_kinematics(clip.skeleton, zeros.data(), rest);
  for (std::size_t j = 0; j < J; ++j) {
    const Eigen::Matrix4f m = Eigen::Map<const Eigen::Matrix4f>(ibm.data() + 16 * j);
    const Eigen::Vector4f p = m * Eigen::Vector4f(float(rest.position[j].x()), float(rest.position[j].y()), float(rest.position[j].z()), 1.f);
    EXPECT_LT(p.head<3>().norm(), 1e-4 * size) << "joint " << j;
  }
  fs::remove_all(dir);
}

TEST(CliExport, GlbJointPositionsAreTheBvhsFk) {
  expect_matches_fk(testing::source_dir() / "samples" / "walk.bvh");
  expect_matches_fk(testing::source_dir() / "samples" / "climb_ladder.bvh");
}

TEST(CliExport, GlbOfRealCapturesMatchesFk) {
  POSEMAP_REQUIRE_MOCAP();
  expect_matches_fk(testing::mocap_dir() / "misc" / "sprint.bvh");
}

// posemap synth ... -o OUT.glb writes the motion it would write as BVH, as glTF.
TEST(CliExport, SynthWritesGlbWhenTheOutputSaysSo) {
  char tmpl[] = "/tmp/posemap-synth-glb-XXXXXX";
  const fs::path dir = ::mkdtemp(tmpl);
  const std::string model = shq((dir / "m.json").string());
  const auto t = run("train " + shq((testing::source_dir() / "samples" / "walk.bvh").string()) +
                     " --every 3 --iterations 20 -o " + model);
  ASSERT_EQ(t.code, 0) << t.output;
  const std::string keys = " --key frame:walk:0 --key frame:walk:-1 -o ";
  const auto b = run("synth " + model + keys + shq((dir / "m.bvh").string()));
  ASSERT_EQ(b.code, 0) << b.output;
  const auto g = run("synth " + model + keys + shq((dir / "m.glb").string()));
  ASSERT_EQ(g.code, 0) << g.output;
  const motion::Clip clip = motion::read_bvh(dir / "m.bvh");
  const Glb glb(read_file(dir / "m.glb"));
  const auto fk = motion::world_positions(clip);
  const auto mine = glb_world_positions(glb, clip.skeleton.joints.size());
  ASSERT_EQ(mine.size(), fk.size());
  double worst = 0;
  for (std::size_t f = 0; f < fk.size(); ++f)
    for (std::size_t j = 0; j < fk[f].size(); ++j) worst = std::max(worst, (mine[f][j] - fk[f][j]).norm());
  // The BVH is written with 6 decimals, the glTF from the doubles: within 1e-4 of the figure's size.
  EXPECT_LT(worst, 1e-4 * motion::skeleton_size(clip.skeleton));
  fs::remove_all(dir);
}

TEST(CliExport, RefusesAnOutputThatIsNotGlbAndAMissingInput) {
  const auto txt = run("export " + shq((testing::source_dir() / "samples" / "walk.bvh").string()) + " -o /tmp/posemap-x.txt");
  EXPECT_NE(txt.code, 0);
  EXPECT_NE(txt.output.find(".glb"), std::string::npos) << txt.output;
  EXPECT_FALSE(fs::exists("/tmp/posemap-x.txt"));
  const auto missing = run("export /nonexistent/clip.bvh -o /tmp/posemap-x.glb");
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.output.find("/nonexistent/clip.bvh"), std::string::npos) << missing.output;
}

}  // namespace
}  // namespace posemap::app
