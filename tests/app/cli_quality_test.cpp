// posemap metrics and posemap render through the built CLI, on the committed
// samples: figures as JSON, a filmstrip PNG, and clear errors.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/image.h"
#include "cli_runner.h"
#include "test_support.h"

namespace posemap::testing {
namespace {

namespace fs = std::filesystem;

std::string sample(const char* name) { return shell_quote((source_dir() / "samples" / name).string()); }

TEST(CliQuality, MetricsOfASampleAgainstItselfAndTheOthers) {
  CliResult r = run_cli(fmt::format("metrics {} --reference {} --json", sample("walk.bvh"), sample("walk.bvh")), false);
  ASSERT_EQ(r.code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  const auto& f = j["figures"];
  for (const char* k : {"joint_speed_max", "joint_speed_p99", "root_turn_max", "slide_mean", "penetration_max",
                        "bone_drift_max", "jerk_p99"})
    ASSERT_TRUE(f.contains(k)) << k;
  EXPECT_DOUBLE_EQ(f["joint_speed_p99"]["ratio"].get<double>(), 1.0);
  EXPECT_EQ(f["penetration_max"]["value"].get<double>(), 0.0);
  // The walk plants its feet: contacts on most frames, little slide.
  EXPECT_GT(f["contact_fraction"]["value"].get<double>(), 0.5);
  EXPECT_LT(f["slide_mean"]["cm"].get<double>(), 20.0);
  // A table with the reference column for people.
  CliResult t = run_cli(fmt::format("metrics {} --reference {} --reference {}", sample("jump_down.bvh"), sample("walk.bvh"),
                                    sample("climb_ladder.bvh")));
  ASSERT_EQ(t.code, 0) << t.output;
  EXPECT_NE(t.output.find("ratio"), std::string::npos) << t.output;
  EXPECT_NE(t.output.find("foot slide"), std::string::npos) << t.output;
  CliResult bad = run_cli("metrics /no/such.bvh");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find("such.bvh"), std::string::npos) << bad.output;
}

TEST(CliQuality, RenderWritesAFilmstrip) {
  fs::path out = fs::temp_directory_path() / fmt::format("posemap_render_{}.png", ::getpid());
  CliResult r = run_cli(fmt::format("render {} -o {} --frames 0:60 --every 10 --cell 120 --columns 3", sample("walk.bvh"),
                                    shell_quote(out.string())));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("6 poses"), std::string::npos) << r.output;
  Image img = decode_png(read_file(out), out.string());
  // 6 poses in rows of 3: two rows of cells 120 px high, three 72 px wide.
  EXPECT_GE(img.height(), 2 * 120);
  EXPECT_GE(img.width(), 3 * 72);
  EXPECT_LT(img.width(), 4 * 72 + 20);
  // Something is drawn: not all white.
  int ink = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) ink += img.get(x, y) != Rgb{255, 255, 255};
  EXPECT_GT(ink, 500);
  fs::remove(out);
  for (const char* view : {"front", "top"})
    EXPECT_EQ(run_cli(fmt::format("render {} -o {} --view {}", sample("climb_ladder.bvh"), shell_quote(out.string()), view)).code, 0);
  fs::remove(out);
  CliResult bad = run_cli(fmt::format("render {} -o {} --frames 50:10", sample("walk.bvh"), shell_quote(out.string())));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find("--frames"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(out));
  CliResult view = run_cli(fmt::format("render {} -o {} --view diagonal", sample("walk.bvh"), shell_quote(out.string())));
  EXPECT_EQ(view.code, 1);
  EXPECT_NE(view.output.find("side, front or top"), std::string::npos) << view.output;
}

}  // namespace
}  // namespace posemap::testing
