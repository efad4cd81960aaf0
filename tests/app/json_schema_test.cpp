// One JSON schema for maps, query answers and synthesised motions
// (docs/api.md, "One schema"): the CLI (`maps` writes maps.json, `query
// --json`, `synth --json`) and the studio API (GET /api/maps, POST
// /api/query, POST /api/synth) run on the same model and inputs, and their
// answers have the same keys with the same JSON types, all the way down,
// apart from the few transport keys each side documents.
#include "app/server_fixture.h"
#include "base/atomic_file.h"
#include "cli_runner.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <set>
#include <string>

#include <unistd.h>

namespace posemap::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::run;
using testing::shq;

// "number" for integers and floats alike: a float that happens to be whole
// (a height of 12.0) prints as 12 in one answer and 12.5 in the other.
std::string type_of(const json& j) {
  if (j.is_number()) return "number";
  return j.type_name();
}

// Every difference of keys or types between a and b, as "path: what".
void compare(const json& a, const json& b, const std::string& path, const std::set<std::string>& only_a,
             const std::set<std::string>& only_b, std::vector<std::string>& out) {
  // null stands for "none" (a base pose without a latent point, a threshold of
  // none): it matches any type.
  if (a.is_null() || b.is_null()) return;
  if (type_of(a) != type_of(b)) {
    out.push_back(fmt::format("{}: {} vs {}", path, type_of(a), type_of(b)));
    return;
  }
  if (a.is_object()) {
    for (const auto& [k, v] : a.items()) {
      const std::string p = path + "." + k;
      if (b.contains(k)) compare(v, b[k], p, only_a, only_b, out);
      else if (!only_a.count(p)) out.push_back(p + ": only in the CLI's answer");
    }
    for (const auto& [k, v] : b.items())
      if (!a.contains(k) && !only_b.count(path + "." + k)) out.push_back(path + "." + k + ": only in the API's answer");
  } else if (a.is_array() && !a.empty() && !b.empty()) {
    compare(a[0], b[0], path + "[0]", only_a, only_b, out);
  }
}

std::vector<std::string> differences(const json& cli, const json& api, const std::set<std::string>& only_cli,
                                     const std::set<std::string>& only_api) {
  std::vector<std::string> out;
  compare(cli, api, "", only_cli, only_api, out);
  return out;
}

class OneSchema : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / fmt::format("posemap_one_schema_{}", ::getpid());
    fs::create_directories(dir_);
    ASSERT_EQ(run("samples -o " + shq(path("samples"))).code, 0);
    auto t = run(fmt::format("train {0}/walk.bvh {0}/jump_down.bvh -o {1} --every 3 --iterations 60 --encoding continuous",
                             shq(path("samples")), shq(model())));
    ASSERT_EQ(t.code, 0) << t.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string model() { return path("model.json"); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }

  // The server with the same model, and requests to it.
  struct Api : testing::ServerFixture {
    Api() : ServerFixture(8 * 1024 * 1024) { server.set_model(posemap::model::PoseModel::load(model()), "model"); }
    json get(const std::string& route) {
      auto r = client().Get(route);
      EXPECT_TRUE(r && r->status == 200) << route << ": " << (r ? r->body : "no answer");
      return r ? json::parse(r->body) : json();
    }
    json post(const std::string& route, const json& body) {
      auto r = client().Post(route, body.dump(), "application/json");
      EXPECT_TRUE(r && r->status == 200) << route << ": " << (r ? r->body : "no answer");
      return r ? json::parse(r->body) : json();
    }
  };
  static fs::path dir_;
};
fs::path OneSchema::dir_;

TEST_F(OneSchema, MapsQueryAndSynthAnswerAlikeFromTheCliAndTheApi) {
  Api api;
  const std::string opts = "--grid 24 --levels 4 --base frame:walk:3 --normalize data";

  // Maps: the CLI's maps.json and GET /api/maps.
  auto m = run(fmt::format("maps {} -o {} --size 64 {}", shq(model()), shq(path("maps")), opts));
  ASSERT_EQ(m.code, 0) << m.output;
  const json cli_maps = json::parse(read_file(path("maps") + "/maps.json"));
  const json api_maps = api.get("/api/maps?grid=24&levels=4&base=frame:walk:3&normalize=data");
  EXPECT_EQ(differences(cli_maps, api_maps, {}, {}), std::vector<std::string>{});
  EXPECT_EQ(cli_maps["maps"]["body"]["level"], api_maps["maps"]["body"]["level"]);

  // Query: `query --json` and POST /api/query (an answer, and an empty one).
  for (const std::string labels : {"L0,L0,L0,L0,L4", "L1,L4,L1,L4,L1"}) {
    auto q = run(fmt::format("query {} --labels {} --threshold p10 --json {}", shq(model()), labels, opts), false);
    ASSERT_EQ(q.code, 0) << q.output;
    const json cli_query = json::parse(q.output);
    const json api_query = api.post("/api/query", {{"labels", labels}, {"threshold", "p10"}, {"grid", 24}, {"levels", 4},
                                                   {"base", "frame:walk:3"}, {"normalize", "data"}, {"limit", 10}});
    EXPECT_EQ(differences(cli_query, api_query, {}, {}), std::vector<std::string>{}) << labels;
    EXPECT_EQ(cli_query["cells"], api_query["cells"]) << labels;
  }

  // Synthesis: `synth --json` and POST /api/synth; the API adds the motion's
  // world positions and where to download it, the CLI the files it wrote.
  auto s = run(fmt::format("synth {} --key frame:walk:0 --key frame:jump_down:10 --frames-per-segment 12 --exact-timing "
                           "--path linear --json -o {}",
                           shq(model()), shq(path("motion.bvh"))),
               false);
  ASSERT_EQ(s.code, 0) << s.output;
  const json cli_synth = json::parse(s.output);
  const json api_synth = api.post("/api/synth", {{"keys", {"frame:walk:0", "frame:jump_down:10"}}, {"path", "linear"},
                                                 {"frames_per_segment", 12}, {"exact_timing", true}});
  EXPECT_EQ(differences(cli_synth, api_synth, {".output"}, {".id", ".model_id", ".bvh_url", ".positions"}),
            std::vector<std::string>{});
  EXPECT_EQ(cli_synth["frames"], api_synth["frames"]);
}

}  // namespace
}  // namespace posemap::app
