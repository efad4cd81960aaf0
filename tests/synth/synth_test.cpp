// Synthesis on models trained on real clips and on the built-in samples.
#include "synth/synth.h"
#include "synth/key_poses.h"

#include <gtest/gtest.h>

#include <cmath>

#include "base/error.h"
#include "maps/maps_fixture.h"
#include "maps/pose_maps.h"
#include "motion/fk.h"
#include "motion/samples.h"

namespace posemap::synth {
namespace {

std::vector<ResolvedKey> keys_of(const model::PoseModel& model, const std::vector<std::string>& specs,
                                 const QueryContext& ctx = {}) {
  std::vector<KeySpec> k;
  for (const auto& s : specs) k.push_back(parse_key_spec(s));
  return resolve_keys(model, k, ctx);
}

// The clip passes through its keys: the frame at each key is f(key), or for
// a frame key the captured frame (blended in over f(x), method.md §6.5).
void expect_passes_through_keys(const model::PoseModel& model, const SynthResult& r, bool compare_root) {
  ASSERT_EQ(r.key_frames.size(), r.keys.size());
  EXPECT_EQ(r.clip.frame_count(), r.path.rows());
  EXPECT_EQ(r.clip.frame_time, model.frame_time());
  EXPECT_EQ(r.clip.skeleton.channel_count, model.skeleton().channel_count);
  double size = motion::skeleton_size(model.skeleton());  // motion/fk.h
  for (size_t k = 0; k < r.keys.size(); ++k) {
    int f = r.key_frames[k];
    EXPECT_NEAR((r.path.row(f).transpose() - r.keys[k].x).norm(), 0.0, 1e-12);
    Eigen::RowVectorXd want = model_key_pose(model, r.keys[k]);
    Eigen::RowVectorXd got = r.clip.frames.row(f);
    // Joint positions relative to the pelvis agree (heading removed when the
    // root travels by integrated velocity), unless the foot lock moved the
    // legs there: then by no more than it says (twice: root-relative).
    Eigen::MatrixX3d a = motion::normalized_positions(model.skeleton(), want.data(), compare_root);
    Eigen::MatrixX3d b = motion::normalized_positions(model.skeleton(), got.data(), compare_root);
    if (r.key_change[k] > 0) {
      EXPECT_LE((a - b).rowwise().norm().maxCoeff(), 2 * r.key_change[k] + 1e-6 * size) << "key " << k;
      continue;
    }
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6 * size) << "key " << k;
    if (compare_root) {
      EXPECT_LT((want - got).cwiseAbs().maxCoeff(), 1e-6) << "key " << k;
    }
  }
}

TEST(Synth, LinearPathPassesThroughItsKeysPaperEncoding) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model(motion::EncodingKind::Paper);
  auto keys = keys_of(model, {"frame:131_01:0", "frame:131_03:20", "x:0.1,-0.2", "frame:131_01:-1"});
  SynthOptions o;
  o.source = Source::Model;  // the paper's f(x) synthesis
  o.path = PathKind::Linear;  // the paper's straight segments
  o.frames_per_segment = 12;
  o.exact_timing = true;  // the paper's fixed frames per segment
  o.foot_lock = false;
  SynthResult r = synthesize(model, keys, o);
  EXPECT_FALSE(r.foot_lock);
  EXPECT_EQ(r.path.rows(), 1 + 3 * 12);
  EXPECT_EQ(r.key_frames, (std::vector<int>{0, 12, 24, 36}));
  expect_passes_through_keys(model, r, true);
  // Straight segments: every frame on its key-to-key line, in order (spaced
  // by the retiming, not evenly).
  for (int k = 0; k < 3; ++k) {
    Eigen::RowVector2d a = r.path.row(12 * k), d = r.path.row(12 * (k + 1)) - a;
    double last = 0;
    for (int f = 12 * k + 1; f <= 12 * (k + 1); ++f) {
      Eigen::RowVector2d v = r.path.row(f) - a;
      double t = v.dot(d) / d.squaredNorm();
      EXPECT_LT((v - t * d).norm(), 1e-9 * (1 + d.norm())) << "frame " << f;
      EXPECT_GT(t, last) << "frame " << f;
      last = t;
    }
  }
  EXPECT_NEAR(r.mean_height, r.straight_mean_height, 1e-9 * std::abs(r.mean_height) + 1e-9);
}

TEST(Synth, ConfidentPathStaysHigherAndPassesThroughKeys) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model(motion::EncodingKind::Continuous);
  auto keys = keys_of(model, {"frame:131_01:0", "frame:131_03:-1", "frame:131_01:30"});
  SynthOptions o;
  o.source = Source::Model;  // the paper's f(x) synthesis
  o.path = PathKind::Confident;
  o.tempo_data = true;
  SynthResult r = synthesize(model, keys, o);
  expect_passes_through_keys(model, r, false);
  EXPECT_GE(r.mean_height, r.straight_mean_height);
  EXPECT_GT(r.path.rows(), 3);
  // Continuous encoding: the root travels (integrated velocity), it is not pinned.
  double travel = (r.clip.frames.row(r.clip.frame_count() - 1).head<3>() - r.clip.frames.row(0).head<3>()).norm();
  EXPECT_GT(travel, 0.0);
  nlohmann::json j = synth_to_json(r, o);
  EXPECT_EQ(j["path"].size(), static_cast<size_t>(r.path.rows()));
  EXPECT_EQ(j["height"].size(), static_cast<size_t>(r.path.rows()));
}

TEST(Synth, DataTempoFollowsTheTrainingClipsSpeed) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  // A segment along a training clip: the frame count should be close to the
  // number of training steps it spans.
  int a = maps::training_row(model, "131_01", 5), b = maps::training_row(model, "131_01", 15);
  double along = 0;
  for (int i = a; i < b; ++i) along += (model.latent().row(i + 1) - model.latent().row(i)).norm();
  double chord = (model.latent().row(b) - model.latent().row(a)).norm();
  auto keys = keys_of(model, {"frame:131_01:5", "frame:131_01:15"});
  SynthOptions o;
  o.source = Source::Model;  // the paper's f(x) synthesis
  o.tempo_data = true;
  SynthResult r = synthesize(model, keys, o);
  int frames = static_cast<int>(r.path.rows()) - 1;
  // About chord / (the clip's mean step there) frames: the tempo is a local
  // average of the training steps.
  double expected = chord / (along / 10.0);
  EXPECT_GE(frames, std::max(1.0, std::floor(expected / 3.0)));
  // The retiming only slows the data's tempo down (where the decoded joints
  // would outrun the training clips), and the frames fill the time it needs.
  ASSERT_EQ(r.segment_need_seconds.size(), 1u);
  EXPECT_NEAR(frames, r.segment_need_seconds[0] / r.clip.frame_time, 0.5 + 1e-9);
  EXPECT_LE(r.over_range, 1.0 + 0.5 / frames + 1e-9);
  EXPECT_GT(r.speed_limit, 0.0);
  EXPECT_GT(latent_speed_near(model, model.latent().row(a + 2).transpose()), 0.0);
}

TEST(Synth, PaperQueriesOnTheBuiltInSamples) {
  // The demo's setting (src/app/cmd_demo.cpp): the three built-in samples,
  // continuous encoding, 1000 SCG iterations with back-constraints, maps against the walk's first
  // frame normalised over the training poses, the paper's two queries with
  // B = 5 and h(x) >= 100.
  std::vector<motion::Clip> clips = motion::sample_clips();
  motion::Dataset data = motion::build_dataset(clips, {});
  gp::SgplvmOptions so;
  so.warn = [](const std::string&) {};
  gp::TrainOptions to;
  to.optimizer_options.max_iterations = 1000;
  to.back_constraints = true;
  model::PoseModel model = model::train_pose_model(data, motion::EncodingKind::Continuous, so, to).model;
  QueryContext ctx;
  ctx.maps.base = "frame:walk:0";
  ctx.threshold = maps::parse_threshold("100");
  ctx.maps.normalization = maps::Normalization::Data;
  auto keys = keys_of(model, {"frame:walk:0", "query:L1,L1,L1,L2,L2", "query:L4,L2,L2,L5,L3", "frame:climb_ladder:-1"}, ctx);
  const std::array<std::array<int, 5>, 2> wanted = {{{1, 1, 1, 2, 2}, {4, 2, 2, 5, 3}}};
  for (int k : {1, 2}) {
    ASSERT_TRUE(keys[static_cast<size_t>(k)].answer.has_value());
    const maps::QueryAnswer& a = *keys[static_cast<size_t>(k)].answer;
    ASSERT_FALSE(a.empty()) << "query " << k << ": " << a.message;
    EXPECT_GT(a.cells, 0);
    // Every candidate has the asked level in every part and clears the
    // threshold.
    for (const auto& c : a.candidates) {
      EXPECT_GE(c.height, 100.0);
      for (int p = 0; p < maps::kPartCount; ++p)
        EXPECT_EQ(c.level[static_cast<size_t>(p)], wanted[static_cast<size_t>(k - 1)][static_cast<size_t>(p)])
            << "query " << k << " part " << p;
    }
    EXPECT_GE(model.height(keys[static_cast<size_t>(k)].x.transpose())(0), 100.0 - 1e-9);
  }
  SynthOptions o;
  o.source = Source::Model;  // the paper's f(x) synthesis
  o.path = PathKind::Confident;
  o.tempo_data = true;
  SynthResult r = synthesize(model, keys, o);
  expect_passes_through_keys(model, r, false);
}

TEST(Synth, BadInputsGiveClearErrors) {
  EXPECT_THROW(parse_key_spec("x:1"), Error);
  EXPECT_THROW(parse_key_spec("x:a,b"), Error);
  EXPECT_THROW(parse_key_spec("frame:walk"), Error);
  EXPECT_THROW(parse_key_spec("query:L1,L1@0"), Error);
  EXPECT_THROW(parse_key_spec("query:L1,L1,L1,L2,L2@x"), Error);
  EXPECT_THROW(parse_key_spec("somewhere"), Error);
  EXPECT_EQ(parse_key_spec("query:L1,L1,L1,L2,L2@3").rank, 3);
  EXPECT_EQ(parse_key_spec("pose:/a/b:c.bvh:7").file, "/a/b:c.bvh");
  EXPECT_THROW(parse_path_kind("curvy"), Error);
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  EXPECT_THROW(synthesize(model, keys_of(model, {"x:0,0"}), {}), Error);
  SynthOptions o;
  o.source = Source::Model;  // the paper's f(x) synthesis
  o.frames_per_segment = -1;
  EXPECT_THROW(synthesize(model, keys_of(model, {"x:0,0", "x:1,1"}), o), Error);
  EXPECT_THROW(keys_of(model, {"frame:nosuch:0", "x:0,0"}), Error);
  QueryContext ctx;
  ctx.threshold = maps::parse_threshold("1e9");
  try {
    keys_of(model, {"query:L5,L5,L5,L5,L5", "x:0,0"}, ctx);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no answer"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace posemap::synth
