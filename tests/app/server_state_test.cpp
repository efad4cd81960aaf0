// Work that is never lost (issue 27 item 8): the studio autosaves its model,
// the page's session and the last motion to its state folder and a new
// server brings them back under the same model id (a content hash); project
// files carry the same parts through GET/POST /api/project and through
// `posemap pack` / `posemap unpack`.
#include "app/server.h"
#include "app/server_fixture.h"
#include "app/project_file.h"
#include "base/atomic_file.h"
#include "base/content_hash.h"
#include "cli_runner.h"
#include "test_support.h"

#include <httplib.h>
#include <stdlib.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

namespace posemap::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::ServerFixture;

struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = (fs::temp_directory_path() / "posemap-state-XXXXXX").string();
    path = ::mkdtemp(t.data());
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

ServerOptions options(const fs::path& state) {
  ServerOptions o = ServerFixture::options(64 << 20);
  o.state_dir = state;
  return o;
}

json get(httplib::Client& c, const std::string& path, int status = 200) {
  auto r = c.Get(path);
  EXPECT_TRUE(r) << path;
  if (!r) return nullptr;
  EXPECT_EQ(r->status, status) << path << ": " << r->body;
  return json::parse(r->body, nullptr, false);
}

json post(httplib::Client& c, const std::string& path, const std::string& body, int status = 200) {
  auto r = c.Post(path, body, "application/json");
  EXPECT_TRUE(r) << path;
  if (!r) return nullptr;
  EXPECT_EQ(r->status, status) << path << ": " << r->body;
  return json::parse(r->body, nullptr, false);
}

// The walk sample, every 3rd frame, 20 iterations: a model in about a second.
std::string train_walk(httplib::Client& c) {
  const std::string walk = read_file(testing::source_dir() / "samples" / "walk.bvh");
  auto up = c.Post("/api/clips?name=walk", walk, "text/plain");
  EXPECT_TRUE(up && up->status == 200);
  post(c, "/api/train", R"({"every": 3, "iterations": 20})", 202);
  for (int i = 0; i < 3000; ++i) {
    const json j = get(c, "/api/train?since=100000");
    if (j["state"] != "running") {
      EXPECT_EQ(j["state"], "done") << j.dump();
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return get(c, "/api/status")["model"]["id"].get<std::string>();
}

const char* kSession = R"({"keys": [{"x": [0.1, 0.2], "model": "m"}, {"x": [-0.3, 0.4], "spec": "frame:walk:0"}],
                           "labels": [1, 1, 1, 2, 2], "base": "mean", "levels": 5, "thresholdP": 1,
                           "form": {"opt-iterations": "200"}})";
const char* kSynth = R"({"keys": [{"spec": "frame:walk:0"}, {"spec": "frame:walk:-1"}], "frames_per_segment": 10})";

TEST(ServerState, ARestartBringsBackTheModelSessionAndMotionUnderTheSameId) {
  TempDir state;
  std::string id, bvh;
  json motion;
  {
    ServerFixture a(options(state.path));
    auto c = a.client();
    id = train_walk(c);
    ASSERT_EQ(id.size(), 16u);
    // The id names the model file's bytes.
    EXPECT_EQ(content_hash(c.Get("/api/model/file")->body), id);
    post(c, "/api/session", kSession);
    motion = post(c, "/api/synth", kSynth);
    EXPECT_EQ(motion["model_id"], id);
    bvh = c.Get(motion["bvh_url"].get<std::string>())->body;
  }
  for (const char* f : {kModelFileName, kSessionFileName, kMotionFileName, kMotionBvhFileName})
    EXPECT_TRUE(fs::is_regular_file(state.path / f)) << f;
  ServerFixture b(options(state.path));
  const std::string restored = b.server.restore_state(true);
  EXPECT_NE(restored.find("model"), std::string::npos) << restored;
  EXPECT_NE(restored.find("2 keys"), std::string::npos) << restored;
  auto c = b.client();
  EXPECT_EQ(get(c, "/api/status")["model"]["id"], id);
  const json s = get(c, "/api/session");
  EXPECT_EQ(s["session"], json::parse(kSession));
  EXPECT_EQ(s["motion"]["id"], motion["id"]);
  const json m = get(c, "/api/motion");
  EXPECT_EQ(m["frames"], motion["frames"]);
  EXPECT_EQ(m["model_id"], id);
  EXPECT_EQ(m["positions"].size(), motion["positions"].size());
  // The page's download link of the motion still works.
  auto again = c.Get(motion["bvh_url"].get<std::string>());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200);
  EXPECT_EQ(again->body, bvh);
}

TEST(ServerState, ProjectsRoundTripAndBadOnesAreRefusedNamingTheField) {
  ServerFixture a(ServerFixture::options(64 << 20));
  auto c = a.client();
  const std::string id = train_walk(c);
  post(c, "/api/session", kSession);
  const json motion = post(c, "/api/synth", kSynth);
  auto file = c.Get("/api/project");
  ASSERT_TRUE(file);
  ASSERT_EQ(file->status, 200);
  const Project p = project_from_text(file->body, "project");
  EXPECT_EQ(model_id_of(p.model_text), id);
  EXPECT_EQ(p.clips, std::vector<std::string>{"walk"});

  ServerFixture b(ServerFixture::options(64 << 20));
  auto d = b.client();
  auto open = d.Post("/api/project", file->body, "application/json");
  ASSERT_TRUE(open);
  ASSERT_EQ(open->status, 200) << open->body;
  EXPECT_EQ(get(d, "/api/status")["model"]["id"], id);
  EXPECT_EQ(get(d, "/api/session")["session"], json::parse(kSession));
  const json m = get(d, "/api/motion");
  EXPECT_EQ(m["frames"], motion["frames"]);
  EXPECT_EQ(d.Get(m["bvh_url"].get<std::string>())->status, 200);

  auto expect_400 = [&](const std::string& route, const std::string& body, const std::string& mentions) {
    const json e = post(d, route, body, 400);
    EXPECT_NE(e.value("error", std::string()).find(mentions), std::string::npos) << route << ": " << e.dump();
  };
  expect_400("/api/project", "{}", "posemap-project");
  json bad = json::parse(file->body);
  bad["session"]["labels"] = {1, 2};
  expect_400("/api/project", bad.dump(), "'labels'");
  expect_400("/api/session", R"({"keys": [{"x": [1]}]})", "keys[0]");
  // A motion of another model is not opened with this one.
  json other = json::parse(file->body);
  other["motion"]["model_id"] = "0000000000000000";
  ASSERT_EQ(d.Post("/api/project", other.dump(), "application/json")->status, 200);
  get(d, "/api/motion", 404);
}

TEST(ServerState, PackAndUnpackReadAndWriteTheStudiosProjects) {
  TempDir dir;
  {
    ServerFixture a(ServerFixture::options(64 << 20));
    auto c = a.client();
    train_walk(c);
    post(c, "/api/session", kSession);
    post(c, "/api/synth", kSynth);
    write_file_atomic(dir.path / "a.posemap", c.Get("/api/project")->body);
  }
  using testing::run;
  using testing::shq;
  const auto un = run("unpack " + shq((dir.path / "a.posemap").string()) + " -o " + shq((dir.path / "parts").string()));
  ASSERT_EQ(un.code, 0) << un.output;
  EXPECT_NE(un.output.find("2 keys"), std::string::npos) << un.output;
  for (const char* f : {kModelFileName, kSessionFileName, kMotionFileName, kMotionBvhFileName})
    EXPECT_TRUE(fs::is_regular_file(dir.path / "parts" / f)) << f;
  const auto pk = run("pack " + shq((dir.path / "parts").string()) + " -o " + shq((dir.path / "b.posemap").string()));
  ASSERT_EQ(pk.code, 0) << pk.output;
  const Project a = project_from_text(read_file(dir.path / "a.posemap"), "a");
  const Project b = project_from_text(read_file(dir.path / "b.posemap"), "b");
  EXPECT_EQ(model_id_of(a.model_text), model_id_of(b.model_text));
  EXPECT_EQ(a.session, b.session);
  EXPECT_EQ(a.motion, b.motion);
  EXPECT_EQ(a.motion_bvh, b.motion_bvh);
  // A model file is not a project: refused, naming the file and the tag.
  const auto bad = run("unpack " + shq((dir.path / "parts" / kModelFileName).string()) + " -o " +
                       shq((dir.path / "x").string()));
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.output.find("posemap-project"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir.path / "x"));
}

}  // namespace
}  // namespace posemap::app
