// The studio server in-process on a free port, driven by an httplib client:
// bad requests get a 4xx with a message, requests are answered while a
// training job runs, and a job can be cancelled.
// Eigen (via app/server.h) before httplib.h: glibc's <resolv.h>, which
// httplib includes, defines a macro _res that breaks Eigen's headers.
#include "app/server.h"
#include "app/server_fixture.h"
#include "base/atomic_file.h"
#include "test_support.h"

#include <httplib.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <string>
#include <thread>

namespace posemap::app {
namespace {

using nlohmann::json;

struct Fixture : testing::ServerFixture {
  explicit Fixture(std::size_t max_body = 8 * 1024 * 1024) : ServerFixture(max_body) {}
};

std::string sprint_text() { return read_file(testing::mocap_dir() / "misc" / "sprint.bvh"); }

json body_of(const httplib::Result& r) { return json::parse(r->body); }

// Waits until the job leaves "running" (or `until` says stop waiting).
json wait_job(httplib::Client& c, const std::function<bool(const json&)>& until) {
  for (int i = 0; i < 3000; ++i) {
    auto r = c.Get("/api/train?since=100000000");
    if (r && r->status == 200) {
      json j = json::parse(r->body);
      if (until(j)) return j;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return json{{"state", "timeout"}};
}

// Uploads sprint.bvh and trains a small model (every 10th frame: 45 frames),
// with back-constraints.
void train_small_model(httplib::Client& c) {
  auto up = c.Post("/api/clips?name=sprint", sprint_text(), "text/plain");
  ASSERT_TRUE(up);
  ASSERT_EQ(up->status, 200) << up->body;
  auto t = c.Post("/api/train", R"({"every": 10, "iterations": 40, "back_constraints": true})", "application/json");
  ASSERT_TRUE(t);
  ASSERT_EQ(t->status, 202) << t->body;
  const json j = wait_job(c, [](const json& j) { return j["state"] != "running"; });
  ASSERT_EQ(j["state"], "done") << j.dump();
}

void expect_4xx(const httplib::Result& r, int status, const std::string& mentions, const std::string& what) {
  ASSERT_TRUE(r) << what << ": no answer";
  EXPECT_EQ(r->status, status) << what << ": " << r->body;
  const json j = json::parse(r->body, nullptr, false);
  ASSERT_TRUE(j.is_object() && j.contains("error")) << what << ": " << r->body;
  EXPECT_NE(j["error"].get<std::string>().find(mentions), std::string::npos) << what << ": " << j["error"];
}

TEST(Server, NoModelYetIsAConflictNotACrash) {
  Fixture f;
  auto c = f.client();
  expect_4xx(c.Get("/api/model"), 409, "no model", "model before training");
  expect_4xx(c.Get("/api/pose?x=0&y=0"), 409, "no model", "pose before training");
  expect_4xx(c.Post("/api/train", "{}", "application/json"), 409, "no clips", "train without clips");
  expect_4xx(c.Post("/api/train/cancel", "{}", "application/json"), 409, "no training job", "cancel without a job");
  auto s = c.Get("/api/status");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->status, 200);
  EXPECT_TRUE(body_of(s)["model"].is_null());
}

TEST(Server, BadRequestsGet4xxWithAMessage) {
  POSEMAP_REQUIRE_MOCAP();
  Fixture f(1024 * 1024);
  auto c = f.client();
  train_small_model(c);

  // A good request first, so the 4xx below are about the input.
  auto good = c.Get("/api/pose?x=0.1&y=-0.2");
  ASSERT_TRUE(good);
  ASSERT_EQ(good->status, 200) << good->body;
  const json pose = body_of(good);
  EXPECT_EQ(pose["positions"].size(), 3 * json::parse(c.Get("/api/model")->body)["joints"].size());

  expect_4xx(c.Get("/api/pose?x=abc&y=0"), 400, "'x'", "latent point not a number");
  expect_4xx(c.Get("/api/pose?x=nan&y=0"), 400, "'x'", "NaN latent point");
  expect_4xx(c.Get("/api/pose?x=1e999&y=0"), 400, "'x'", "infinite latent point");
  expect_4xx(c.Get("/api/pose?x=0"), 400, "'y'", "missing coordinate");
  expect_4xx(c.Get("/api/maps?grid=1000000000"), 400, "grid", "a grid of a billion cells");
  expect_4xx(c.Get("/api/maps?grid=31622"), 400, "grid", "a grid of a billion cells (G²)");
  expect_4xx(c.Get("/api/latent/grid?grid=-3"), 400, "grid", "negative grid");
  expect_4xx(c.Get("/api/maps?base=frame:nosuchclip:0"), 400, "nosuchclip", "unknown clip in a base spec");
  expect_4xx(c.Get("/api/maps?base=pose:/etc/passwd:0"), 400, "not accepted", "base pose from a server file");
  expect_4xx(c.Post("/api/query", "{\"labels\": [1, 1", "application/json"), 400, "malformed JSON", "truncated JSON");
  expect_4xx(c.Post("/api/query", "[1, 2]", "application/json"), 400, "object", "JSON not an object");
  expect_4xx(c.Post("/api/query", R"({"labels": [1, 1, 1]})", "application/json"), 400, "labels", "three labels");
  expect_4xx(c.Post("/api/query", R"({"labels": [9, 0, 0, 0, 0]})", "application/json"), 400, "labels[0]", "label beyond B");
  expect_4xx(c.Post("/api/query", R"({"labels": [0, "L9", 0, 0, 0]})", "application/json"), 400, "labels[1]",
             "string label beyond B");
  expect_4xx(c.Post("/api/query", R"({"labels": [0, 0, "Lx", 0, 0]})", "application/json"), 400, "labels[2]",
             "string item not a label");
  expect_4xx(c.Post("/api/query", R"({"labels": [0, 0, 0, true, 0]})", "application/json"), 400, "labels[3]",
             "item neither integer nor string");
  expect_4xx(c.Post("/api/query", R"({"labels": "L1,L1,L1,L2,L2", "threshold": "p-banana"})", "application/json"),
             400, "banana", "bad threshold");
  expect_4xx(c.Post("/api/synth", R"({"keys": [{"x": [0, 0]}]})", "application/json"), 400, "two key", "one key");
  expect_4xx(c.Post("/api/synth", R"({"keys": [{"x": [0, "a"]}, {"x": [1, 1]}]})", "application/json"), 400,
             "keys[0]", "key not a number");
  expect_4xx(c.Post("/api/synth", R"({"keys": [{"x": [0, 0]}, {"x": [1, 1]}], "frames_per_segment": 1e12})",
                    "application/json"),
             400, "frames_per_segment", "absurd frame count");
  expect_4xx(c.Post("/api/clips?name=junk", "HIERARCHY\nROOT Hips {\n", "text/plain"), 400, "junk", "broken BVH upload");
  // Misspelt fields are refused, not ignored; so are keys far outside the
  // latent box, a subsample beyond the page's limit, and a clip of another
  // skeleton at upload (not at Train).
  expect_4xx(c.Post("/api/train", R"({"iterationz": 5})", "application/json"), 400, "iterationz", "unknown train field");
  expect_4xx(c.Post("/api/query", R"({"labels": "L1,L1,L1,L2,L2", "treshold": "p5"})", "application/json"), 400,
             "treshold", "unknown query field");
  expect_4xx(c.Post("/api/synth", R"({"keys": [{"x": [0, 0]}, {"x": [1, 1]}], "smoth": true})", "application/json"),
             400, "smoth", "unknown synth field");
  expect_4xx(c.Post("/api/synth", R"({"keys": [{"x": [0, 0]}, {"x": [1e6, 1]}]})", "application/json"), 400,
             "keys[1]", "a key at 1e6");
  expect_4xx(c.Post("/api/train", R"({"every": 500})", "application/json"), 400, "every", "subsample over 100");
  expect_4xx(c.Post("/api/train", R"({"frames": {"sprint": [10, 5]}})", "application/json"), 400, "frames", "empty range");
  expect_4xx(c.Post("/api/clips?name=other", read_file(testing::mocap_dir() / "bandai" / "dataset-1_run_normal_001.bvh"),
                    "text/plain"),
             400, "cannot be trained with the clips already added", "a clip of another skeleton");
  expect_4xx(c.Post("/api/model", "{\"format\": \"not-a-model\"}", "application/json"), 400, "", "foreign model file");
  expect_4xx(c.Get("/api/synth/999.bvh"), 404, "999", "unknown motion");
  expect_4xx(c.Get("/api/no/such/route"), 404, "no such API route", "unknown API route");
  expect_4xx(c.Get("/../../etc/passwd"), 400, "bad path", "a path outside the assets");
  expect_4xx(c.Get("/no-such-asset.js"), 404, "no such page", "an unknown asset");
  // Bodies over the limit are refused before the handler sees them.
  auto big = c.Post("/api/clips?name=big", std::string(2 * 1024 * 1024, 'x'), "text/plain");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413);

  // The server is still fine.
  // An empty answer offers its nearest matches, on the default scale and threshold.
  auto q = c.Post("/api/query", R"({"labels": "L1,L5,L1,L5,L1", "grid": 40})", "application/json");
  ASSERT_TRUE(q);
  ASSERT_EQ(q->status, 200) << q->body;
  const json qa = body_of(q);
  EXPECT_EQ(qa["normalization"], "balanced");
  EXPECT_EQ(qa["threshold_percentile"], 1);
  if (qa["cells"] == 0) {
    ASSERT_FALSE(qa["nearest"].empty()) << qa.dump();
    EXPECT_GT(qa["nearest_distance"].get<int>(), 0);
  }
  // The same query with the labels as an array of single labels.
  auto q2 = c.Post("/api/query", R"({"labels": ["L1", 5, "l1", " L5 ", 1], "grid": 40})", "application/json");
  ASSERT_TRUE(q2);
  ASSERT_EQ(q2->status, 200) << q2->body;
  EXPECT_EQ(body_of(q2)["labels"], qa["labels"]);
  EXPECT_EQ(body_of(q2)["cells"], qa["cells"]);
  const json st = body_of(c.Get("/api/status"));
  EXPECT_EQ(st["defaults"]["threshold"], "p1");
  EXPECT_EQ(st["max_every"], 100);

  auto again = c.Get("/api/pose?x=0.1&y=-0.2");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200);
  EXPECT_EQ(body_of(again)["positions"], pose["positions"]);
}

TEST(Server, AnswersDuringTrainingAndCancels) {
  POSEMAP_REQUIRE_MOCAP();
  Fixture f;
  auto c = f.client();
  train_small_model(c);
  const json first_model = body_of(c.Get("/api/model"));

  // A long job: far more iterations than it will get to run.
  auto t = c.Post("/api/train", R"({"every": 3, "iterations": 100000})", "application/json");
  ASSERT_TRUE(t);
  ASSERT_EQ(t->status, 202) << t->body;
  json running = wait_job(c, [](const json& j) { return j["state"] != "running" || j["iteration"].get<int>() >= 2; });
  ASSERT_EQ(running["state"], "running") << running.dump();

  // Requests are served while it runs, on the model trained before.
  auto c2 = f.client();
  auto pose = c2.Get("/api/pose?x=0&y=0");
  ASSERT_TRUE(pose);
  EXPECT_EQ(pose->status, 200) << pose->body;
  auto maps = c2.Get("/api/maps?grid=20&base=rest");
  ASSERT_TRUE(maps);
  EXPECT_EQ(maps->status, 200) << maps->body;
  EXPECT_EQ(body_of(maps)["parts"].size(), 5u);
  auto model = c2.Get("/api/model");
  ASSERT_TRUE(model);
  EXPECT_EQ(body_of(model)["frames"], first_model["frames"]);
  // One job at a time.
  expect_4xx(c2.Post("/api/train", "{}", "application/json"), 409, "already running", "second job");

  auto cancel = c.Post("/api/train/cancel", "{}", "application/json");
  ASSERT_TRUE(cancel);
  ASSERT_EQ(cancel->status, 200) << cancel->body;
  const json done = wait_job(c, [](const json& j) { return j["state"] != "running"; });
  EXPECT_EQ(done["state"], "cancelled") << done.dump();
  EXPECT_LT(done["iteration"].get<int>(), 100000);
  // Cancel keeps the previous model; the partial one (every 3rd frame: about
  // 150 rows, not 45) loads only when asked for.
  EXPECT_FALSE(done["model_ready"].get<bool>());
  EXPECT_TRUE(done["partial_available"].get<bool>());
  EXPECT_EQ(body_of(c.Get("/api/model"))["frames"], first_model["frames"]);
  auto partial = c.Post("/api/train/partial", "{}", "application/json");
  ASSERT_TRUE(partial);
  ASSERT_EQ(partial->status, 200) << partial->body;
  const json after = body_of(c.Get("/api/model"));
  EXPECT_GT(after["frames"].get<int>(), 100);
  // Another model, another id (the content hash of its file).
  EXPECT_NE(after["id"], first_model["id"]);
  expect_4xx(c.Post("/api/train/partial", "{}", "application/json"), 409, "no partial model", "partial twice");
}

TEST(Server, ModelFileRoundTripsThroughTheApi) {
  POSEMAP_REQUIRE_MOCAP();
  Fixture f;
  auto c = f.client();
  train_small_model(c);
  auto file = c.Get("/api/model/file");
  ASSERT_TRUE(file);
  ASSERT_EQ(file->status, 200);
  const json before = body_of(c.Get("/api/pose?x=0.3&y=0.1"));

  Fixture g;
  auto c2 = g.client();
  auto open = c2.Post("/api/model", file->body, "application/json");
  ASSERT_TRUE(open);
  ASSERT_EQ(open->status, 200) << open->body;
  const json after = body_of(c2.Get("/api/pose?x=0.3&y=0.1"));
  EXPECT_EQ(before["channels"], after["channels"]);
  EXPECT_EQ(before["height"], after["height"]);
}

TEST(Server, SynthesisGivesABvhThatReadsBack) {
  POSEMAP_REQUIRE_MOCAP();
  Fixture f;
  auto c = f.client();
  train_small_model(c);
  auto r = c.Post("/api/synth", R"({"keys": [{"spec": "frame:sprint:0"}, {"x": [0.5, 0.5]}, {"spec": "frame:sprint:-1"}],
                                     "frames_per_segment": 12})",
                  "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json j = body_of(r);
  EXPECT_EQ(j["frames"].get<int>(), 25);
  const int joints = j["joints"].get<int>();
  EXPECT_EQ(j["positions"].size(), static_cast<std::size_t>(25 * joints * 3));
  auto bvh = c.Get(j["bvh_url"].get<std::string>());
  ASSERT_TRUE(bvh);
  ASSERT_EQ(bvh->status, 200);
  EXPECT_EQ(bvh->body.rfind("HIERARCHY", 0), 0u);
  EXPECT_NE(bvh->body.find("Frames: 25"), std::string::npos);
}

// GPDM through the API: "dynamics" in the training settings and the model
// summary, and "continue" in a synthesis request (docs/api.md).
TEST(Server, DynamicsTrainAndContinue) {
  Fixture f;
  auto c = f.client();
  const std::string walk = read_file(std::filesystem::path(POSEMAP_TEST_SOURCE_DIR) / "samples" / "walk.bvh");
  auto up = c.Post("/api/clips?name=walk", walk, "text/plain");
  ASSERT_TRUE(up);
  ASSERT_EQ(up->status, 200) << up->body;
  const char* cont = R"({"keys": [{"spec": "frame:walk:5"}], "continue": 1})";
  for (const char* dynamics : {"none", "2-balanced"}) {
    auto t = c.Post("/api/train", json{{"every", 3}, {"iterations", 30}, {"dynamics", dynamics}}.dump(),
                    "application/json");
    ASSERT_TRUE(t);
    ASSERT_EQ(t->status, 202) << t->body;
    const json j = wait_job(c, [](const json& j) { return j["state"] != "running"; });
    ASSERT_EQ(j["state"], "done") << j.dump();
    EXPECT_EQ(j["settings"]["dynamics"], dynamics);
    EXPECT_EQ(body_of(c.Get("/api/model"))["dynamics"], dynamics);
    if (std::string(dynamics) == "none") {
      expect_4xx(c.Post("/api/synth", R"({"keys": [{"spec": "frame:walk:5"}], "continue": 1, "source": "model"})",
                        "application/json"),
                 400, "dynamics", "the model's continuation without dynamics");
      // Captured frames continue without dynamics.
      auto r = c.Post("/api/synth", cont, "application/json");
      ASSERT_TRUE(r);
      ASSERT_EQ(r->status, 200) << r->body;
      EXPECT_EQ(body_of(r)["source"], "captured");
      continue;
    }
    auto r = c.Post("/api/synth", cont, "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    EXPECT_GT(body_of(r)["frames"].get<int>(), 5);
    expect_4xx(c.Post("/api/synth", R"({"keys": [{"spec": "frame:walk:5"}], "continue": 99})", "application/json"), 400,
               "continue", "continue too long");
  }
  expect_4xx(c.Post("/api/train", R"({"dynamics": "3"})", "application/json"), 400, "dynamics", "bad dynamics");
}

}  // namespace
}  // namespace posemap::app
