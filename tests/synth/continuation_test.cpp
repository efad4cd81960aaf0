// Continuing a motion by the GPDM dynamics (synth/continuation.h,
// method.md §6.6) on the built-in samples: from a walk frame, 2 s of
// continuation keep walking, the root travelling forward at every stage.
#include "synth/continuation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "base/error.h"
#include "maps/pose_maps.h"
#include "motion/dataset.h"
#include "motion/metrics.h"
#include "motion/samples.h"

namespace posemap::synth {
namespace {

void quiet(const std::string&) {}

model::PoseModel dynamics_model(int order, int iterations = 300) {
  motion::DatasetOptions dopt;
  dopt.every = 2;
  motion::Dataset data = motion::build_dataset(motion::sample_clips(), dopt);
  gp::SgplvmOptions so;
  so.warn = quiet;
  so.dynamics.order = order;
  so.dynamics.balanced = true;
  gp::TrainOptions to;
  to.back_constraints = true;
  to.optimizer_options.max_iterations = iterations;
  return model::train_pose_model(data, motion::EncodingKind::Continuous, so, to).model;
}

// The root's ground-plane position per frame (up axis left out).
std::vector<Eigen::Vector2d> ground_track(const motion::Clip& clip, const motion::Figure& figure) {
  motion::Track t = motion::make_track(clip, figure.root);
  std::vector<Eigen::Vector2d> out;
  for (const auto& f : t.position) {
    const Eigen::Vector3d p = f[static_cast<size_t>(figure.root)];
    Eigen::Vector2d g;
    int k = 0;
    for (int a = 0; a < 3; ++a)
      if (a != figure.up_axis) g(k++) = p(a);
    out.push_back(g);
  }
  return out;
}

TEST(Continuation, FromAWalkFrameKeepsWalking) {
  // Second order: the first-order mean at 15 fps settles after half a
  // second (bench/bench_gpdm.cpp has both).
  const model::PoseModel m = dynamics_model(2);
  ResolvedKey key;
  key.spec = parse_key_spec("frame:walk:10");
  key.x = m.latent().row(maps::training_row(m, "walk", 10)).transpose();
  SynthResult r = synthesize_continuation(m, key, 2.0);
  EXPECT_NEAR((r.clip.frame_count() - 1) * r.clip.frame_time, 2.0, 0.25);
  ASSERT_GE(r.keys.size(), 5u);

  // The walk's own pace: root distance per second over the training clip.
  const std::vector<motion::Clip> train = training_reconstruction(m);
  const motion::Clip& walk = train.front();
  ASSERT_EQ(walk.name, "walk");
  const motion::Figure fig = motion::analyse_figure({&walk});
  const auto wt = ground_track(walk, fig);
  const double walk_speed = (wt.back() - wt.front()).norm() / ((walk.frame_count() - 1) * walk.frame_time);
  ASSERT_GT(walk_speed, 0);

  // Forward steadily: in every half second the root moves on along the
  // first half second's direction, by at least a third of the walk's pace.
  const auto ct = ground_track(r.clip, fig);
  const int half = static_cast<int>(std::lround(0.5 / r.clip.frame_time));
  const Eigen::Vector2d dir = (ct[static_cast<size_t>(half)] - ct[0]).normalized();
  for (size_t f = 0; f + static_cast<size_t>(half) < ct.size(); f += static_cast<size_t>(half)) {
    const double along = (ct[f + static_cast<size_t>(half)] - ct[f]).dot(dir) / 0.5;
    EXPECT_GT(along, walk_speed / 3) << "from frame " << f << " (walk pace " << walk_speed << " units/s)";
  }
  // The joints stay within the retiming's limit (the training
  // reconstruction's p95 joint speed, method.md §6.4).
  EXPECT_LT(r.over_range, 1.1);
  ASSERT_TRUE(r.metrics && r.metrics->reference);
  EXPECT_LT(r.metrics->clip.joint_speed_p99, 1.1 * r.metrics->reference->joint_speed_p99);
  std::printf("continuation: over_range %.3f, joint speed p99 %.4g (reference %.4g), max %.4g (%.4g), slide p95 %.4g (%.4g)\n",
              r.over_range, r.metrics->clip.joint_speed_p99, r.metrics->reference->joint_speed_p99,
              r.metrics->clip.joint_speed_max, r.metrics->reference->joint_speed_max, r.metrics->clip.slide_p95,
              r.metrics->reference->slide_p95);
}

TEST(Continuation, RefusesAModelWithoutDynamics) {
  const model::PoseModel m = dynamics_model(0, 0);
  ResolvedKey key;
  key.x = m.latent().row(0).transpose();
  try {
    synthesize_continuation(m, key, 1.0);
    FAIL() << "a model without dynamics was continued";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--dynamics"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace posemap::synth
