// Our forward kinematics against three.js's BVHLoader (npm three, run under
// node by tests/motion/threejs_fk.mjs) on every shared clip, to 1e-4 of the
// skeleton's size.  three.js reads position channels additively; on the
// Bandai files (which we read as Replace, like Blender) we compare our reading
// forced to Add, and check the Replace reading separately by feeding three.js
// a copy whose OFFSETs are zero on the position-channel axes (then adding and
// replacing are the same thing).
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "base/atomic_file.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

namespace posemap::motion {
namespace {

namespace fs = std::filesystem;

std::string quoted(const fs::path& p) {
  std::string s = "'";
  for (char c : p.string()) s += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return s + "'";
}

// Skips (returns false) when node or three.js is not installed.
bool threejs_available(std::string& why) {
  if (std::system("command -v node >/dev/null 2>&1") != 0) {
    why = "node is not installed";
    return false;
  }
  if (!fs::exists(testing::source_dir() / "web/node_modules/three/examples/jsm/loaders/BVHLoader.js")) {
    why = "web/node_modules/three is absent (run: cd web && npm ci)";
    return false;
  }
  return true;
}

struct Reference {
  std::vector<std::string> joints;
  std::vector<std::vector<Eigen::Vector3d>> frames;
};

Reference run_threejs(const fs::path& bvh) {
  fs::path out = fs::temp_directory_path() / fmt::format("posemap_threejs_{}.json", ::getpid());
  std::string cmd = fmt::format("node {} {} {} > {}", quoted(testing::source_dir() / "tests/motion/threejs_fk.mjs"),
                                quoted(bvh), quoted(testing::source_dir() / "web"), quoted(out));
  int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << cmd;
  nlohmann::json j = nlohmann::json::parse(read_file(out));
  fs::remove(out);
  Reference r;
  r.joints = j.at("joints").get<std::vector<std::string>>();
  for (const auto& frame : j.at("frames")) {
    std::vector<Eigen::Vector3d> f;
    for (const auto& p : frame) f.emplace_back(p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>());
    r.frames.push_back(std::move(f));
  }
  return r;
}

// Largest distance between our world positions and three.js's, over all frames.
double worst_difference(const Clip& clip, const Reference& ref) {
  EXPECT_EQ(static_cast<int>(ref.frames.size()), clip.frame_count());
  std::vector<std::string> names;
  for (const Joint& j : clip.skeleton.joints) names.push_back(j.name);
  EXPECT_EQ(names, ref.joints);
  auto ours = world_positions(clip);
  double worst = 0;
  for (size_t f = 0; f < std::min(ours.size(), ref.frames.size()); ++f) {
    if (ours[f].size() != ref.frames[f].size()) return 1e300;
    for (size_t j = 0; j < ours[f].size(); ++j) worst = std::max(worst, (ours[f][j] - ref.frames[f][j]).norm());
  }
  return worst;
}

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define POSEMAP_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(POSEMAP_ASAN)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// Under the sanitizers (where every frame costs ~10x) one clip per rig is
// enough: the release run covers all sixteen.
bool selected(const fs::path& file) {
  if (!kSanitized) return true;
  const std::string rel = fs::relative(file, testing::mocap_dir()).generic_string();
  for (const char* keep : {"cmu_mb/49_04.bvh", "cmu_max/131_01.bvh", "cmu_daz/02_03.bvh",
                           "bandai/dataset-1_dash_normal_001.bvh", "misc/sprint.bvh"})
    if (rel == keep) return true;
  return false;
}

TEST(FkThreejs, EverySharedFileMatchesBvhLoader) {
  POSEMAP_REQUIRE_MOCAP();
  std::string why;
  if (!threejs_available(why)) GTEST_SKIP() << why;
  int files = 0, replace_files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(testing::mocap_dir())) {
    if (entry.path().extension() != ".bvh" || !selected(entry.path())) continue;
    ++files;
    SCOPED_TRACE(entry.path().string());
    Clip detected = read_bvh(entry.path());
    const double tol = 1e-4 * skeleton_size(detected.skeleton);
    Reference ref = run_threejs(entry.path());

    // three.js adds position channels to the OFFSET.
    Clip added = read_bvh(entry.path(), BvhReadOptions{PositionReading::Add});
    double worst = worst_difference(added, ref);
    EXPECT_LE(worst, tol) << "Add reading vs three.js";
    std::printf("  %s: largest difference from three.js %.3g (%.2g of the skeleton size)\n",
                entry.path().filename().string().c_str(), worst, worst / skeleton_size(detected.skeleton));

    if (detected.skeleton.position_reading == PositionReading::Replace) {
      ++replace_files;
      // Blender's reading: the channel values are the translation.  The same
      // clip with those OFFSET components zeroed, read additively by three.js,
      // must give our Replace positions.
      Clip zeroed = detected;
      zeroed.skeleton.position_reading = PositionReading::Add;
      for (Joint& j : zeroed.skeleton.joints)
        for (Channel c : j.channels)
          if (is_position(c)) j.offset[channel_axis(c)] = 0.0;
      fs::path tmp = fs::temp_directory_path() / fmt::format("posemap_replace_{}.bvh", ::getpid());
      write_bvh(tmp, zeroed);
      Reference blender_like = run_threejs(tmp);
      fs::remove(tmp);
      EXPECT_LE(worst_difference(detected, blender_like), tol) << "Replace reading vs channel-values-as-translation";
      // And the two readings really differ on these files (the hips sit at
      // about 90 cm, not twice that).
      auto a = world_positions(added), r = world_positions(detected);
      double apart = 0;
      for (size_t f = 0; f < a.size(); ++f)
        for (size_t j = 0; j < a[f].size(); ++j) apart = std::max(apart, (a[f][j] - r[f][j]).norm());
      EXPECT_GT(apart, 100 * tol);
    }
  }
  EXPECT_EQ(files, kSanitized ? 5 : 16);
  EXPECT_EQ(replace_files, kSanitized ? 1 : 7);
}

TEST(FkThreejs, OddChannelLayoutsMatchBvhLoader) {
  // Subsets and orders of channels three.js also reads: position channels on a
  // non-root joint, a rotation-only root, YXZ / XZY orders, a joint with only
  // two rotations.
  std::string why;
  if (!threejs_available(why)) GTEST_SKIP() << why;
  const char* text =
      "HIERARCHY\nROOT root\n{\n\tOFFSET 1 2 3\n\tCHANNELS 3 Yrotation Xrotation Zrotation\n"
      "\tJOINT a\n\t{\n\t\tOFFSET 0 4 0\n\t\tCHANNELS 5 Zposition Xrotation Xposition Zrotation Yrotation\n"
      "\t\tJOINT b\n\t\t{\n\t\t\tOFFSET 2 0 1\n\t\t\tCHANNELS 2 Yrotation Xrotation\n"
      "\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 0 3\n\t\t\t}\n\t\t}\n\t}\n"
      "\tJOINT c\n\t{\n\t\tOFFSET -1 0 0\n\t\tCHANNELS 3 Xrotation Zrotation Yrotation\n"
      "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -2 0\n\t\t}\n\t}\n}\n"
      "MOTION\nFrames: 3\nFrame Time: 0.1\n"
      "10 20 30 0.5 40 -0.25 50 60 70 80 90 100 110\n"
      "-170 95 -45 1.5 -89 2 179 -60 33 12 -7 88 -120\n"
      "0 0 0 0 0 0 0 0 0 0 0 0 0\n";
  fs::path tmp = fs::temp_directory_path() / fmt::format("posemap_odd_{}.bvh", ::getpid());
  write_file_atomic(tmp, text);
  Clip clip = read_bvh(tmp, BvhReadOptions{PositionReading::Add});
  Reference ref = run_threejs(tmp);
  fs::remove(tmp);
  EXPECT_LE(worst_difference(clip, ref), 1e-4 * skeleton_size(clip.skeleton));
}

}  // namespace
}  // namespace posemap::motion
