// Synthesis from captured frames (method.md §6.8), on models of the built-in
// samples and of real clips: frames of one clip play as captured, jumps are
// blended without pops, keys are exact, the root travels as captured, and a
// continuation keeps walking without dynamics.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>

#include "base/error.h"
#include "maps/pose_maps.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/fk.h"
#include "motion/fk_runtime.h"
#include "motion/metrics.h"
#include "motion/samples.h"
#include "synth/continuation.h"
#include "synth/synth.h"
#include "test_support.h"

namespace posemap::synth {
namespace {

void quiet(const std::string&) {}

model::PoseModel model_of(const std::vector<motion::Clip>& clips, motion::EncodingKind encoding, int iterations = 150) {
  motion::Dataset data = motion::build_dataset(clips, {});
  gp::SgplvmOptions so;
  so.warn = quiet;
  gp::TrainOptions to;
  to.back_constraints = true;
  to.optimizer_options.max_iterations = iterations;
  return model::train_pose_model(data, encoding, so, to).model;
}

const model::PoseModel& samples_model() {
  static const model::PoseModel m = model_of(motion::sample_clips(), motion::EncodingKind::Continuous);
  return m;
}

// The captured timing (the CLI's default; SynthOptions' own is 30 frames a segment).
SynthOptions data_tempo() {
  SynthOptions o;
  o.tempo_data = true;
  return o;
}

std::vector<ResolvedKey> keys_of(const model::PoseModel& model, const std::vector<std::string>& specs) {
  std::vector<KeySpec> k;
  for (const auto& s : specs) k.push_back(parse_key_spec(s));
  return resolve_keys(model, k, {});
}

// Horizontal path length of the motion root.
double travel(const motion::Clip& clip, const motion::Figure& fig) {
  motion::Track t = motion::make_track(clip, fig.root);
  double s = 0;
  for (int f = 1; f < t.frames(); ++f) {
    Eigen::Vector3d d = t.position[static_cast<size_t>(f)][static_cast<size_t>(fig.root)] -
                        t.position[static_cast<size_t>(f - 1)][static_cast<size_t>(fig.root)];
    d[fig.up_axis] = 0;
    s += d.norm();
  }
  return s;
}

motion::Clip slice(const motion::Clip& c, int a, int b) {
  motion::Clip out = c;
  out.frames = c.frames.middleRows(a, b - a + 1);
  return out;
}

// Frames a..b of one clip: the output is those frames (joint positions with
// the pelvis at the origin and the heading removed), at their time, with
// their root travel, and no jump.
void expect_plays_the_clip(const model::PoseModel& model, const motion::Clip& source, int a, int b) {
  SynthResult r = synthesize(model, keys_of(model, {fmt::format("frame:{}:{}", source.name, a),
                                                    fmt::format("frame:{}:{}", source.name, b)}),
                             data_tempo());
  EXPECT_EQ(r.source, Source::Captured);
  EXPECT_TRUE(r.transitions.empty());
  EXPECT_TRUE(r.model_spans.empty());
  ASSERT_EQ(r.clip.frame_count(), b - a + 1);
  EXPECT_DOUBLE_EQ(r.clip.frame_time, source.frame_time);
  const motion::CompiledSkeleton fk(model.skeleton());
  const double size = motion::skeleton_size(model.skeleton());
  for (int f = 0; f < r.clip.frame_count(); ++f) {
    Eigen::MatrixX3d got = motion::normalized_positions(model.skeleton(), r.clip.frames.row(f).data(), false);
    Eigen::MatrixX3d want = motion::normalized_positions(model.skeleton(), source.frames.row(a + f).data(), false);
    ASSERT_LT((got - want).cwiseAbs().maxCoeff(), 1e-6 * size) << "frame " << f;
  }
  ASSERT_EQ(r.key_error_cm.size(), 2u);
  EXPECT_LT(r.key_error_cm[0], 1e-6);
  EXPECT_LT(r.key_error_cm[1], 1e-6);
  ASSERT_EQ(r.segment_captured_seconds.size(), 1u);
  EXPECT_NEAR(r.segment_seconds[0], r.segment_captured_seconds[0], 1e-9);
  const motion::Figure fig = motion::analyse_figure({&source});
  const double want_travel = travel(slice(source, a, b), fig);
  ASSERT_GT(want_travel, 0);
  EXPECT_NEAR(travel(r.clip, fig) / want_travel, 1.0, 1e-6);
}

TEST(Captured, FramesOfOneClipPlayAsCaptured) {
  const model::PoseModel& m = samples_model();
  expect_plays_the_clip(m, motion::sample_walk(), 5, 80);
}

TEST(Captured, FramesOfOneClipPlayAsCapturedPaperEncoding) {
  // The paper encoding carries the root position; the captured source plays
  // the same frames through the continuous encoding.
  static const model::PoseModel m = model_of(motion::sample_clips(), motion::EncodingKind::Paper, 60);
  expect_plays_the_clip(m, motion::sample_walk(), 10, 60);
}

TEST(Captured, JumpsAreBlendedAndFrameKeysExact) {
  const model::PoseModel& m = samples_model();
  SynthResult r = synthesize(m, keys_of(m, {"frame:walk:10", "frame:jump_down:40", "frame:climb_ladder:-1"}), data_tempo());
  ASSERT_EQ(r.key_frames.size(), 3u);
  for (double e : r.key_error_cm) EXPECT_LT(e, 1.0);  // issue 24: frame keys within 1 cm
  EXPECT_FALSE(r.transitions.empty() && r.model_spans.empty()) << "three clips joined without a jump";
  for (const Transition& t : r.transitions) {
    EXPECT_GT(t.frame, 0);
    EXPECT_LT(t.frame, r.clip.frame_count());
    EXPECT_GT(t.blend_seconds, 0);
  }
  ASSERT_TRUE(r.metrics && r.metrics->reference);
  // No pop: the fastest joint never moves faster than the captures' fastest
  // by half again, and at most 0.5 % of the steps beyond their 99.9th percentile.
  EXPECT_LE(r.metrics->clip.fastest_speed_max, 1.5 * r.metrics->reference->fastest_speed_max);
  EXPECT_LE(r.metrics->clip.pop_share, 0.005 + 1e-12);
  EXPECT_LE(r.metrics->clip.penetration_max * r.metrics->figure.cm_per_unit, 1.0);
  // The report names the source and the jumps.
  const nlohmann::json j = synth_to_json(r, {});
  EXPECT_EQ(j["source"], "captured");
  EXPECT_EQ(j["captured"]["transitions"].size(), r.transitions.size());
  EXPECT_EQ(j["keys"][1]["reached"], "captured frame");
  EXPECT_FALSE(j["keys"][1]["approximate"].get<bool>());
}

TEST(Captured, NearestQueryMatchIsMarkedApproximate) {
  const model::PoseModel& m = samples_model();
  std::vector<ResolvedKey> keys = keys_of(m, {"frame:walk:10", "frame:walk:60"});
  // A query key whose answer is empty (a nearest match), between the two.
  ResolvedKey q;
  q.spec.kind = KeySpec::Kind::Query;
  q.spec.text = "query:L1,L1,L1,L1,L1";
  q.x = m.latent().row(maps::training_row(m, "walk", 30)).transpose() + Eigen::Vector2d(1e-3, 0);
  q.answer = maps::QueryAnswer{};
  q.description = "nearest match";
  keys.insert(keys.begin() + 1, q);
  SynthResult r = synthesize(m, keys, data_tempo());
  ASSERT_EQ(r.key_approximate.size(), 3u);
  EXPECT_FALSE(r.key_approximate[0]);
  EXPECT_TRUE(r.key_approximate[1]);
  EXPECT_NE(r.key_reached[1].find("blended"), std::string::npos) << r.key_reached[1];
  const nlohmann::json j = synth_to_json(r, {});
  EXPECT_TRUE(j["keys"][1]["approximate"].get<bool>());
  EXPECT_TRUE(j["keys"][1]["nearest_match"].get<bool>());
  // Blended in and out: the key's frame carries the model's pose there.
  EXPECT_LT(r.key_error_cm[1], 1e-3);
}

TEST(Captured, ContinueKeepsWalkingWithoutDynamics) {
  const model::PoseModel& m = samples_model();
  ResolvedKey key = keys_of(m, {"frame:walk:10"}).front();
  SynthResult r = synthesize_continuation(m, key, 10.0);
  EXPECT_EQ(r.source, Source::Captured);
  EXPECT_NEAR((r.clip.frame_count() - 1) * r.clip.frame_time, 10.0, 0.1);
  const motion::Clip walk = motion::sample_walk();
  const motion::Figure fig = motion::analyse_figure({&walk});
  const double walk_speed = travel(walk, fig) / ((walk.frame_count() - 1) * walk.frame_time);
  const double speed = travel(r.clip, fig) / ((r.clip.frame_count() - 1) * r.clip.frame_time);
  // Issue 24: 0.8-1.25x the captured travel speed for 10 s.
  EXPECT_GT(speed, 0.8 * walk_speed) << speed << " against " << walk_speed;
  EXPECT_LT(speed, 1.25 * walk_speed) << speed << " against " << walk_speed;
  // And it keeps moving: every second travels.
  const int second = static_cast<int>(std::lround(1.0 / r.clip.frame_time));
  for (int f = 0; f + second < r.clip.frame_count(); f += second)
    EXPECT_GT(travel(slice(r.clip, f, f + second), fig), 0.5 * walk_speed) << "second " << f / second;
}

TEST(Captured, FixedTimingWarpsTheCapturedSegment) {
  const model::PoseModel& m = samples_model();
  SynthOptions o;
  o.tempo_data = false;
  o.segment_seconds = {1.0};
  SynthResult r = synthesize(m, keys_of(m, {"frame:walk:5", "frame:walk:65"}), o);
  EXPECT_EQ(r.clip.frame_count(), 31);  // 1 s at 30 fps, both ends
  EXPECT_LT(r.key_error_cm[1], 1e-6);
}

TEST(Captured, RealWalkTravelsAsCaptured) {
  POSEMAP_REQUIRE_MOCAP();
  motion::Clip walk = motion::read_bvh(testing::mocap_dir() / "cmu_mb" / "02_01.bvh");
  walk.frames = walk.frames.bottomRows(walk.frame_count() - 1).eval();  // frame 0 is a T-pose
  motion::Clip run = motion::read_bvh(testing::mocap_dir() / "cmu_mb" / "49_04.bvh");
  run.frames = run.frames.bottomRows(run.frame_count() - 1).eval();
  // Few iterations: two frames of one clip play that clip whatever the map
  // looks like (its own trajectory is the guide), and a full-rate dense
  // model costs ~0.25 s an iteration (more under the sanitizers).
  const model::PoseModel m = model_of({walk, run}, motion::EncodingKind::Continuous, 25);
  expect_plays_the_clip(m, walk, 10, 300);
}

}  // namespace
}  // namespace posemap::synth
