// GPDM dynamics through the built CLI: train --dynamics and its refusals,
// the model file's version and training facts, synth --continue.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "cli_runner.h"
#include "test_support.h"

namespace posemap {
namespace {

namespace fs = std::filesystem;

using testing::CliResult;
std::string shq(const std::string& s) { return testing::shell_quote(s); }
CliResult run(const std::string& args) { return testing::run_cli(args, true); }

class CliGpdm : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("posemap_cli_gpdm_{}", ::getpid());
    fs::create_directories(dir_);
    walk_ = shq((fs::path(POSEMAP_TEST_SOURCE_DIR) / "samples" / "walk.bvh").string());
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
  std::string walk_;
};

TEST_F(CliGpdm, TrainSavesTheDynamicsAndSynthContinues) {
  const std::string model = path("dyn.json");
  CliResult r = run(fmt::format("train {} --every 3 --iterations 30 --dynamics 2 --balanced -o {}", walk_, shq(model)));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("GPDM dynamics 2-balanced"), std::string::npos) << r.output;
  nlohmann::json j = nlohmann::json::parse(read_file(model));
  EXPECT_EQ(j["version"], 3);
  EXPECT_EQ(j["training"]["dynamics"], "2-balanced");
  EXPECT_EQ(j["gp"]["dynamics"]["order"], 2);

  const std::string out = path("cont.bvh");
  r = run(fmt::format("synth {} --key frame:walk:5 --continue 1 --source model -o {}", shq(model), shq(out)));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("continued by"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(out));
  // Its own timing: no other timing option, and one key only.
  r = run(fmt::format("synth {} --key frame:walk:5 --continue 1 --duration 2 -o {}", shq(model), shq(path("x.bvh"))));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--continue sets its own timing"), std::string::npos) << r.output;
  r = run(fmt::format("synth {} --key frame:walk:5 --key frame:walk:9 --continue 1 -o {}", shq(model),
                      shq(path("x.bvh"))));
  EXPECT_NE(r.code, 0);
  EXPECT_FALSE(fs::exists(path("x.bvh")));

  // A path guided by the dynamics between two keys, with its segment report.
  const std::string guided = path("guided.bvh");
  r = run(fmt::format("synth {} --key frame:walk:2 --key frame:walk:20 --path dynamics --source model --json -o {}", shq(model),
                      shq(guided)));
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json g = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  EXPECT_EQ(g["options"]["path"], "dynamics");
  ASSERT_EQ(g["dynamics"]["segments"].size(), 1u);
  EXPECT_GE(g["dynamics"]["segments"][0]["steps"].get<int>(), 2);
  EXPECT_LE(g["dynamics"]["segments"][0]["energy"].get<double>(), g["dynamics"]["segments"][0]["chord_energy"].get<double>());
  EXPECT_TRUE(fs::exists(guided));
}

TEST_F(CliGpdm, RefusalsNameTheOption) {
  const std::string plain = path("plain.json");
  CliResult r = run(fmt::format("train {} --every 3 --iterations 5 -o {}", walk_, shq(plain)));
  ASSERT_EQ(r.code, 0) << r.output;
  r = run(fmt::format("synth {} --key frame:walk:5 --continue 1 --source model -o {}", shq(plain), shq(path("c.bvh"))));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--dynamics"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("c.bvh")));
  // Captured frames continue without dynamics.
  r = run(fmt::format("synth {} --key frame:walk:5 --continue 1 -o {}", shq(plain), shq(path("captured.bvh"))));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("from captured frames"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(path("captured.bvh")));
  r = run(fmt::format("synth {} --key frame:walk:2 --key frame:walk:9 --path dynamics -o {}", shq(plain), shq(path("c.bvh"))));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--path dynamics needs a model trained with dynamics"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("c.bvh")));

  r = run(fmt::format("train {} --every 3 --iterations 5 --dynamics 1 --model sparse -o {}", walk_, shq(path("s.json"))));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--model dense"), std::string::npos) << r.output;
  r = run(fmt::format("train {} --every 3 --iterations 5 --balanced -o {}", walk_, shq(path("s.json"))));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("--dynamics 1 or 2"), std::string::npos) << r.output;
  r = run(fmt::format("train {} --every 3 --iterations 5 --dynamics 3 -o {}", walk_, shq(path("s.json"))));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("expected none, 1 or 2"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("s.json")));
}

}  // namespace
}  // namespace posemap
