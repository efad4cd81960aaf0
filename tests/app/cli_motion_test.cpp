// The motion commands through the built CLI: inspect, convert, fk.  Exit
// codes, messages and the files they write.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "cli_runner.h"
#include "test_support.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;

// shq, run, CliResult, mocap_dir, ... (cli_runner.h, test_support.h).
using namespace testing;

class CliMotion : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("posemap_cli_motion_{}", ::getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

std::string mocap(const char* file) { return (testing::mocap_dir() / file).string(); }

TEST_F(CliMotion, InspectReportsTheSkeletonAndWarnings) {
  POSEMAP_REQUIRE_MOCAP();
  CliResult r = run("inspect " + shq(mocap("cmu_mb/02_01.bvh")));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("frames:      344"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("31 joints, 7 End Sites, 96 channels"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("Hips [Xposition Yposition Zposition Zrotation Yrotation Xrotation] order ZYX"),
            std::string::npos);
  EXPECT_NE(r.output.find("LeftToeBase_end (End Site)"), std::string::npos);
  EXPECT_NE(r.output.find("zero length"), std::string::npos);
  EXPECT_NE(r.output.find("T-pose"), std::string::npos);
  EXPECT_NE(r.output.find("position channels: add (detected"), std::string::npos);
  EXPECT_NE(r.output.find("height:"), std::string::npos);

  CliResult b = run("inspect " + shq(mocap("bandai/dataset-1_dash_normal_001.bvh")));
  ASSERT_EQ(b.code, 0) << b.output;
  EXPECT_NE(b.output.find("position channels: replace (detected"), std::string::npos) << b.output;
  EXPECT_NE(b.output.find("warnings:    none"), std::string::npos) << b.output;
  CliResult forced = run("inspect --position-channels add " + shq(mocap("bandai/dataset-1_dash_normal_001.bvh")));
  ASSERT_EQ(forced.code, 0) << forced.output;
  EXPECT_NE(forced.output.find("position channels: add (forced"), std::string::npos) << forced.output;

  CliResult max = run("inspect " + shq(mocap("cmu_max/131_01.bvh")));
  EXPECT_NE(max.output.find("order ZXY"), std::string::npos);
  EXPECT_NE(max.output.find("order ZYX"), std::string::npos);
}

TEST_F(CliMotion, InspectWarnsAboutAnOddFrameTime) {
  write_file_atomic(path("slow.bvh"),
                    "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\n"
                    "Frame Time: 30\n0\n");
  CliResult r = run("inspect " + shq(path("slow.bvh")));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("frame rate written in place of seconds"), std::string::npos) << r.output;
}

TEST_F(CliMotion, BadInputFailsNamingTheLineAndWritesNothing) {
  write_file_atomic(path("bad.bvh"),
                    "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 2 Xrotation Yrotation\n}\nMOTION\nFrames: 2\n"
                    "Frame Time: 0.1\n0 0\n0 zero\n");
  const std::string bad = shq(path("bad.bvh"));
  for (const std::string& cmd : {"inspect " + bad, "fk " + bad + " -o " + shq(path("out.json")),
                                 "convert " + bad + " -o " + shq(path("out.bvh"))}) {
    SCOPED_TRACE(cmd);
    CliResult r = run(cmd);
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("bad.bvh:11: frame 1, value 2: expected a number, found 'zero'"), std::string::npos)
        << r.output;
  }
  EXPECT_FALSE(fs::exists(path("out.json")));
  EXPECT_FALSE(fs::exists(path("out.bvh")));
  CliResult missing = run("inspect " + shq(path("nope.bvh")));
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.output.find("nope.bvh"), std::string::npos) << missing.output;
  CliResult usage = run("fk " + bad);  // no -o
  EXPECT_NE(usage.code, 0);
  CliResult reading = run("inspect --position-channels sideways " + bad);
  EXPECT_NE(reading.code, 0);
}

// Issue 25: a name that is not UTF-8 cannot go into the JSON model file.  A
// Latin-1 joint name is refused by every reader, with the file and line, at
// once (train used to run every iteration, then die with json type_error
// 316); a Latin-1 file name trains, its clip named with the byte escaped.
TEST_F(CliMotion, ALatin1JointNameIsRefusedWithTheLine) {
  write_file_atomic(path("latin1.bvh"),
                    "HIERARCHY\nROOT Hanche\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nJOINT \xC9paule\n{\n"
                    "OFFSET 0 1 0\nCHANNELS 1 Xrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\nMOTION\nFrames: 3\n"
                    "Frame Time: 0.1\n0 0\n1 1\n2 2\n");
  const std::string in = shq(path("latin1.bvh"));
  for (const std::string& cmd : {"inspect " + in, "convert " + in + " -o " + shq(path("out.bvh")),
                                 "train " + in + " --iterations 5 -o " + shq(path("m.json"))}) {
    SCOPED_TRACE(cmd);
    CliResult r = run(cmd);
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find("latin1.bvh:6: joint name '\\xC9paule' is not UTF-8 text"), std::string::npos)
        << r.output;
    EXPECT_EQ(r.output.find("internal error"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(path("out.bvh")));
  EXPECT_FALSE(fs::exists(path("m.json")));
}

TEST_F(CliMotion, ALatin1FileNameTrainsWithItsNameEscaped) {
  ASSERT_EQ(run("samples -o " + shq(path("samples"))).code, 0);
  const std::string clip = path("caf\xE9.bvh"), model = path("mod\xE8le.json");
  fs::copy_file(path("samples/walk.bvh"), clip);
  CliResult r = run(fmt::format("train {} --every 4 --iterations 3 --json -o {}", shq(clip), shq(model)), false);
  ASSERT_EQ(r.code, 0) << run(fmt::format("train {} --every 4 --iterations 3 -o {}", shq(clip), shq(model))).output;
  const nlohmann::json summary = nlohmann::json::parse(r.output);
  EXPECT_EQ(summary["model"], path("mod\\xE8le.json"));
  const nlohmann::json file = nlohmann::json::parse(read_file(model));
  EXPECT_EQ(file["segments"][0]["name"], "caf\\xE9");
  // The escaped name is the clip's name everywhere (--frames, keys).
  CliResult f = run(fmt::format("train {} --frames 'caf\\xE9:0:40' --every 4 --iterations 2 -o {}", shq(clip),
                                shq(path("m2.json"))));
  EXPECT_EQ(f.code, 0) << f.output;
}

TEST_F(CliMotion, ConvertTrimsAndSubsamples) {
  POSEMAP_REQUIRE_MOCAP();
  const std::string in = mocap("cmu_max/131_01.bvh");
  CliResult r = run("convert " + shq(in) + " -o " + shq(path("out.bvh")) + " --frames 10:101 --every 4");
  ASSERT_EQ(r.code, 0) << r.output;
  motion::Clip a = motion::read_bvh(in);
  motion::Clip b = motion::read_bvh(path("out.bvh"));
  ASSERT_EQ(b.frame_count(), 23);  // 10, 14, ..., 98
  EXPECT_NEAR(b.frame_time, 4 * a.frame_time, 1e-9);
  ASSERT_EQ(a.skeleton.joints.size(), b.skeleton.joints.size());
  for (size_t j = 0; j < a.skeleton.joints.size(); ++j) {
    EXPECT_EQ(a.skeleton.joints[j].name, b.skeleton.joints[j].name);
    EXPECT_EQ(a.skeleton.joints[j].channels, b.skeleton.joints[j].channels);
    EXPECT_EQ(a.skeleton.joints[j].offset, b.skeleton.joints[j].offset);
  }
  for (int i = 0; i < b.frame_count(); ++i)
    EXPECT_LE((b.frames.row(i) - a.frames.row(10 + 4 * i)).cwiseAbs().maxCoeff(), 1e-6) << i;

  // Open-ended ranges and the whole clip.
  ASSERT_EQ(run("convert " + shq(in) + " -o " + shq(path("tail.bvh")) + " --frames 990:").code, 0);
  EXPECT_EQ(motion::read_bvh(path("tail.bvh")).frame_count(), 4);
  ASSERT_EQ(run("convert " + shq(in) + " -o " + shq(path("all.bvh"))).code, 0);
  EXPECT_EQ(motion::read_bvh(path("all.bvh")).frames, a.frames);

  for (const char* bad : {"--frames 5:5", "--frames 0:995", "--frames x:3", "--frames 7", "--every 0"}) {
    SCOPED_TRACE(bad);
    CliResult e = run("convert " + shq(in) + " -o " + shq(path("bad.bvh")) + " " + bad);
    EXPECT_EQ(e.code, 1) << e.output;
    EXPECT_NE(e.output.find("error:"), std::string::npos) << e.output;
    EXPECT_FALSE(fs::exists(path("bad.bvh")));
  }
}

TEST_F(CliMotion, FkWritesWorldPositionsInTheAgreedForm) {
  POSEMAP_REQUIRE_MOCAP();
  for (const char* file : {"misc/sprint.bvh", "bandai/dataset-1_run_normal_001.bvh"}) {
    SCOPED_TRACE(file);
    CliResult r = run("fk " + shq(mocap(file)) + " -o " + shq(path("fk.json")));
    ASSERT_EQ(r.code, 0) << r.output;
    nlohmann::json j = nlohmann::json::parse(read_file(path("fk.json")));
    ASSERT_TRUE(j.is_object());
    EXPECT_EQ(j.size(), 2u);
    motion::Clip clip = motion::read_bvh(mocap(file));
    const auto& names = j.at("joints");
    ASSERT_EQ(names.size(), clip.skeleton.joints.size());
    for (size_t k = 0; k < names.size(); ++k) EXPECT_EQ(names[k].get<std::string>(), clip.skeleton.joints[k].name);
    auto world = motion::world_positions(clip);
    const auto& frames = j.at("frames");
    ASSERT_EQ(frames.size(), world.size());
    double worst = 0;
    for (size_t f = 0; f < world.size(); ++f) {
      ASSERT_EQ(frames[f].size(), world[f].size());
      for (size_t k = 0; k < world[f].size(); ++k)
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, std::abs(frames[f][k][static_cast<size_t>(c)].get<double>() - world[f][k][c]));
    }
    EXPECT_LE(worst, 1e-9 * motion::skeleton_size(clip.skeleton));
  }
  // Bandai: detected Replace puts the hips near 90 cm; forcing add doubles it.
  const std::string bandai = shq(mocap("bandai/dataset-1_run_normal_001.bvh"));
  ASSERT_EQ(run("fk " + bandai + " -o " + shq(path("r.json"))).code, 0);
  ASSERT_EQ(run("fk --position-channels add " + bandai + " -o " + shq(path("a.json"))).code, 0);
  auto hips_y = [&](const std::string& p) {
    return nlohmann::json::parse(read_file(p)).at("frames")[0][1][1].get<double>();
  };
  EXPECT_LT(hips_y(path("r.json")), 110.0);
  EXPECT_GT(hips_y(path("a.json")), 150.0);
}

}  // namespace
}  // namespace posemap
