// Trim and "in place" for a motion's download (app/motion_edit.h; issue 27
// item 4): the frames kept are the frames asked, in place the root stays
// over one ground point while its height and every rotation are as captured;
// the studio's download routes take ?in=&out=&in_place=1.
#include "app/motion_edit.h"

#include "app/server.h"
#include "app/server_fixture.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>

namespace posemap::app {
namespace {

using nlohmann::json;

motion::Clip walk() { return motion::read_bvh(testing::source_dir() / "samples" / "walk.bvh"); }

TEST(MotionEdit, TrimKeepsTheFramesAskedAndInPlaceHoldsTheRootOverOnePoint) {
  const motion::Clip c = walk();
  const motion::Clip t = edit_for_download(c, {10, 19, false, 1});
  ASSERT_EQ(t.frame_count(), 10);
  EXPECT_EQ(t.frames, c.frames.middleRows(10, 10));
  const motion::Clip p = edit_for_download(c, {10, 59, true, 1});
  ASSERT_EQ(p.frame_count(), 50);
  const auto before = motion::world_positions(c), after = motion::world_positions(p);
  const int root = travelling_joint(c.skeleton, 1);
  ASSERT_GE(root, 0);
  const auto r = static_cast<std::size_t>(root);
  // The walk travels; in place its root stays over the first kept frame's point.
  EXPECT_GT(std::abs(before[59][r].x() - before[10][r].x()) + std::abs(before[59][r].z() - before[10][r].z()), 10.0);
  for (int f = 0; f < 50; ++f) {
    const auto& a = after[static_cast<std::size_t>(f)][r];
    EXPECT_NEAR(a.x(), before[10][r].x(), 1e-9);
    EXPECT_NEAR(a.z(), before[10][r].z(), 1e-9);
    EXPECT_NEAR(a.y(), before[static_cast<std::size_t>(10 + f)][r].y(), 1e-9);  // the height moves as captured
  }
  // Every rotation channel is untouched.
  for (const auto& j : c.skeleton.joints) {
    for (std::size_t k = 0; k < j.channels.size(); ++k) {
      if (!motion::is_rotation(j.channels[k])) continue;
      const Eigen::Index col = j.first_channel + static_cast<Eigen::Index>(k);
      EXPECT_EQ(p.frames.col(col), c.frames.col(col).segment(10, 50)) << j.name;
    }
  }
  EXPECT_THROW(edit_for_download(c, {20, 10, false, 1}), Error);
  EXPECT_THROW(edit_for_download(c, {0, c.frame_count(), false, 1}), Error);
}

TEST(MotionEdit, TheStudiosDownloadsTakeInOutAndInPlace) {
  testing::ServerFixture f(testing::ServerFixture::options(64 << 20));
  auto c = f.client();
  ASSERT_EQ(c.Post("/api/clips?name=walk", read_file(testing::source_dir() / "samples" / "walk.bvh"), "text/plain")->status, 200);
  ASSERT_EQ(c.Post("/api/train", R"({"every": 3, "iterations": 20})", "application/json")->status, 202);
  for (int i = 0; i < 3000 && json::parse(c.Get("/api/train")->body)["state"] == "running"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  auto r = c.Post("/api/synth", R"({"keys": [{"spec": "frame:walk:0"}, {"spec": "frame:walk:-1"}], "frames_per_segment": 30})",
                  "application/json");
  ASSERT_EQ(r->status, 200) << r->body;
  const std::string url = json::parse(r->body)["bvh_url"];
  auto cut = c.Get(url + "?in=5&out=14&in_place=1");
  ASSERT_EQ(cut->status, 200) << cut->body;
  const motion::Clip m = motion::parse_bvh(cut->body, "cut");
  EXPECT_EQ(m.frame_count(), 10);
  const int root = travelling_joint(m.skeleton, 1);
  ASSERT_GE(root, 0);
  const auto pos = motion::world_positions(m);
  EXPECT_NEAR(pos[9][static_cast<std::size_t>(root)].x(), pos[0][static_cast<std::size_t>(root)].x(), 1e-6);
  auto glb = c.Get(url.substr(0, url.size() - 4) + ".glb?in=5&out=14");
  ASSERT_EQ(glb->status, 200);
  EXPECT_EQ(glb->body.substr(0, 4), "glTF");
  auto bad = c.Get(url + "?in=14&out=5");
  EXPECT_EQ(bad->status, 400);
  EXPECT_NE(bad->body.find("'out'"), std::string::npos) << bad->body;
  EXPECT_EQ(c.Get(url + "?in_place=yes")->status, 400);
}

// The timeline's per-key times and holds (issue 27 item 4): "time" on every
// key after the first sets the second at which each is reached; "hold" keeps
// a key's pose still after it.
TEST(MotionEdit, KeyTimesSetWhenEachKeyIsReachedAndHoldsKeepItsPose) {
  testing::ServerFixture f(testing::ServerFixture::options(64 << 20));
  auto c = f.client();
  ASSERT_EQ(c.Post("/api/clips?name=walk", read_file(testing::source_dir() / "samples" / "walk.bvh"), "text/plain")->status, 200);
  ASSERT_EQ(c.Post("/api/train", R"({"every": 3, "iterations": 20})", "application/json")->status, 202);
  for (int i = 0; i < 3000 && json::parse(c.Get("/api/train")->body)["state"] == "running"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  for (const char* source : {"captured", "model"}) {
    const json body = {{"source", source},
                       {"keys", {{{"spec", "frame:walk:0"}}, {{"spec", "frame:walk:15"}, {"time", 1.0}},
                                 {{"spec", "frame:walk:-1"}, {"time", 3.5}}}}};
    auto r = c.Post("/api/synth", body.dump(), "application/json");
    ASSERT_EQ(r->status, 200) << source << ": " << r->body;
    const json j = json::parse(r->body);
    const double dt = j["frame_time"];
    const std::vector<int> kf = j["key_frames"];
    ASSERT_EQ(kf.size(), 3u);
    EXPECT_NEAR(kf[1] * dt, 1.0, 1.5 * dt) << source;
    EXPECT_NEAR(kf[2] * dt, 3.5, 1.5 * dt) << source;
  }
  auto bad = [&](const char* keys, const char* mentions) {
    auto r = c.Post("/api/synth", std::string(R"({"keys": )") + keys + "}", "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << keys;
    EXPECT_NE(r->body.find(mentions), std::string::npos) << r->body;
  };
  // A hold keeps a key's pose, the root included, still for its seconds.
  const char* three = R"([{"spec": "frame:walk:0"}, {"spec": "frame:walk:15"}, {"spec": "frame:walk:-1"}])";
  const json plain = json::parse(c.Post("/api/synth", std::string(R"({"keys": )") + three + "}", "application/json")->body);
  json held_keys = json::parse(three);
  held_keys[1]["hold"] = 0.5;
  auto hr = c.Post("/api/synth", json{{"keys", held_keys}}.dump(), "application/json");
  ASSERT_EQ(hr->status, 200) << hr->body;
  const json held = json::parse(hr->body);
  const double dt = held["frame_time"];
  const int n = static_cast<int>(std::lround(0.5 / dt));
  EXPECT_EQ(held["frames"].get<int>(), plain["frames"].get<int>() + n);
  EXPECT_EQ(held["holds"], (json{0, n, 0}));
  const int k1 = held["key_frames"][1], k2 = held["key_frames"][2];
  EXPECT_EQ(k1, plain["key_frames"][1].get<int>());
  EXPECT_EQ(k2, plain["key_frames"][2].get<int>() + n);
  const std::vector<double> pos = held["positions"];
  const std::size_t per = pos.size() / held["frames"].get<std::size_t>();
  for (int f = k1 + 1; f <= k1 + n; ++f)
    for (std::size_t i = 0; i < per; ++i)
      ASSERT_EQ(pos[static_cast<std::size_t>(f) * per + i], pos[static_cast<std::size_t>(k1) * per + i]) << "frame " << f;
  bad(R"([{"spec": "frame:walk:0"}, {"spec": "frame:walk:5", "hold": -1}])", "keys[1].hold");
  bad(R"([{"spec": "frame:walk:0"}, {"spec": "frame:walk:5", "time": 1}, {"spec": "frame:walk:9"}])", "keys[2]: no 'time'");
  bad(R"([{"spec": "frame:walk:0"}, {"spec": "frame:walk:5", "time": 2}, {"spec": "frame:walk:9", "time": 1}])", "later than");
  bad(R"([{"spec": "frame:walk:0", "time": 1}, {"spec": "frame:walk:5", "time": 2}])", "keys[0].time must be 0");
}

}  // namespace
}  // namespace posemap::app
