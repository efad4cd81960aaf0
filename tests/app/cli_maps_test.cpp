// The maps and synthesis commands through the built CLI: parts, latent, maps,
// query, synth and demo.  Exit codes, messages, the files they write.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "base/image.h"
#include "motion/bvh.h"
#include "cli_runner.h"
#include "test_support.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;

// shq, run, CliResult, mocap_dir, ... (cli_runner.h, test_support.h).
using namespace testing;

// One small model of the built-in samples for the whole suite.
class CliMaps : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / fmt::format("posemap_cli_maps_{}", ::getpid());
    fs::create_directories(dir_);
    CliResult s = run("samples -o " + shq((dir_ / "samples").string()));
    ASSERT_EQ(s.code, 0) << s.output;
    CliResult t = run(fmt::format("train {0}/walk.bvh {0}/jump_down.bvh {0}/climb_ladder.bvh -o {1} --every 2 "
                                  "--iterations 150 --encoding continuous",
                                  shq((dir_ / "samples").string()), shq(model())));
    ASSERT_EQ(t.code, 0) << t.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string model() { return (dir_ / "model.json").string(); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static fs::path dir_;
};
fs::path CliMaps::dir_;

TEST_F(CliMaps, PartsOfAModelAndOfAClip) {
  CliResult r = run("parts " + shq(model()));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("Left leg"), std::string::npos);
  CliResult j = run("parts " + shq(path("samples/walk.bvh")) + " --json", false);
  ASSERT_EQ(j.code, 0);
  nlohmann::json parts = nlohmann::json::parse(j.output);
  for (const char* k : {"right_leg", "left_leg", "right_arm", "left_arm", "body"}) EXPECT_FALSE(parts["parts"][k].empty()) << k;
  // The JSON feeds back as an override; a bad override is a clear error.
  write_file_atomic(path("parts.json"), parts.dump());
  EXPECT_EQ(run("parts " + shq(model()) + " --parts " + shq(path("parts.json"))).code, 0);
  write_file_atomic(path("bad.json"), R"({"body": ["Tail"]})");
  CliResult bad = run("parts " + shq(model()) + " --parts " + shq(path("bad.json")));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find("no joint named 'Tail'"), std::string::npos) << bad.output;
}

TEST_F(CliMaps, MapsWritesEveryPictureAndTheRawGrids) {
  fs::path out = path("maps");
  CliResult r = run(fmt::format("maps {} --base frame:walk:0 -o {} --grid 40 --size 200", shq(model()), shq(out.string())));
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"map_right_leg.png", "map_left_leg.png", "map_right_arm.png", "map_left_arm.png",
                        "map_body.png", "latent.png", "overview.png", "maps.json"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
    EXPECT_NE(r.output.find(f), std::string::npos) << f;
  }
  Image png = decode_png(read_file(out / "overview.png"), "overview.png");
  EXPECT_GT(png.width(), 600);
  nlohmann::json j = nlohmann::json::parse(read_file(out / "maps.json"));
  EXPECT_EQ(j["grid"], 40);
  EXPECT_EQ(j["maps"]["body"]["d"].size(), 1600u);
  EXPECT_LE(j["box"]["x0"].get<double>(), j["box"]["x1"].get<double>());
  // Bad base pose: exit 1, a message, and no folder of partial output.
  CliResult bad = run(fmt::format("maps {} --base frame:nosuch:0 -o {}", shq(model()), shq(path("nomaps"))));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find("no clip 'nosuch'"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(path("nomaps")));
}

TEST_F(CliMaps, QueryJsonAndMask) {
  CliResult r = run(fmt::format("query {} --labels L0,L0,L0,L0,L5 --base frame:walk:0 --grid 50 --json --mask {}",
                                shq(model()), shq(path("mask.png"))),
                    false);
  ASSERT_EQ(r.code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["labels"], "L0,L0,L0,L0,L5");
  EXPECT_GT(j["cells"].get<int>(), 0);  // the base pose's own neighbourhood is very similar
  for (const auto& c : j["candidates"]) EXPECT_EQ(c["level"]["body"], 5);
  EXPECT_TRUE(fs::exists(path("mask.png")));
  CliResult bad = run("query " + shq(model()) + " --labels L1,L1,L1");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find("exactly 5 labels"), std::string::npos) << bad.output;
  CliResult bad2 = run("query " + shq(model()) + " --labels L1,L1,L1,L1,L1 --threshold pX");
  EXPECT_EQ(bad2.code, 1);
  EXPECT_NE(bad2.output.find("threshold"), std::string::npos) << bad2.output;
}

TEST_F(CliMaps, SynthWritesABvhThatPassesThroughItsKeys) {
  CliResult r = run(fmt::format("synth {} --key frame:walk:0 --key frame:jump_down:10 --key frame:climb_ladder:-1 "
                                "-o {} --path confident --tempo data --json --picture {}",
                                shq(model()), shq(path("out.bvh")), shq(path("path.png"))),
                    false);
  ASSERT_EQ(r.code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  motion::Clip clip = motion::read_bvh(path("out.bvh"));
  EXPECT_EQ(clip.frame_count(), j["frames"].get<int>());
  EXPECT_EQ(j["height"].size(), j["path"].size());
  EXPECT_EQ(j["keys"].size(), 3u);
  EXPECT_EQ(j["keys"][2]["frame"].get<int>(), clip.frame_count() - 1);
  EXPECT_GE(j["mean_height"].get<double>(), j["straight_mean_height"].get<double>());
  EXPECT_TRUE(fs::exists(path("path.png")));
  CliResult bad = run("synth " + shq(model()) + " --key x:0,0 -o " + shq(path("one.bvh")));
  EXPECT_EQ(bad.code, 1);
  EXPECT_FALSE(fs::exists(path("one.bvh")));
  CliResult both = run("synth " + shq(model()) + " --key x:0,0 --key x:1,1 --frames-per-segment 5 --tempo data -o " +
                       shq(path("two.bvh")));
  EXPECT_EQ(both.code, 1);
  EXPECT_NE(both.output.find("not both"), std::string::npos) << both.output;
}

TEST_F(CliMaps, LatentPictureAndValues) {
  CliResult r = run(fmt::format("latent {} -o {} --grid 30 --size 200 --values {}", shq(model()), shq(path("l.png")),
                                shq(path("l.json"))));
  ASSERT_EQ(r.code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(read_file(path("l.json")));
  EXPECT_EQ(j["height"].size(), 900u);
  EXPECT_LE(j["min"].get<double>(), j["max"].get<double>());
  EXPECT_EQ(decode_png(read_file(path("l.png")), "l.png").height() > 200, true);
}

TEST(CliDemo, RunsTheWholePipelineAndExitsZero) {
  fs::path out = fs::temp_directory_path() / fmt::format("posemap_cli_demo_{}", ::getpid());
  CliResult r = run("demo --quiet --iterations 150 -o " + shq(out.string()));
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"model.json", "latent.png", "overview.png", "map_body.png", "query1.json", "query2.json",
                        "synth.bvh", "synth.json", "path.png", "report.html"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
    EXPECT_NE(r.output.find(f), std::string::npos) << "not announced: " << f;
  }
  std::string html = read_file(out / "report.html");
  EXPECT_NE(html.find("posemap serve --samples"), std::string::npos);
  EXPECT_NE(html.find("overview.png"), std::string::npos);
  EXPECT_GT(motion::read_bvh(out / "synth.bvh").frame_count(), 3);
  fs::remove_all(out);
}

}  // namespace
}  // namespace posemap
