// Back-constraints on real motion (gp/back_constraint.h through the model
// layer's training pipeline): the sample clips' latent trajectories do not
// tear into distant pieces.
#include <gtest/gtest.h>

#include <cstdio>

#include "model/pose_model.h"
#include "motion/dataset.h"
#include "motion/samples.h"

namespace posemap::model {
namespace {

using namespace gp;

void quiet(const std::string&) {}

int tears(const PoseModel& model) { return trajectory_tears(model).tears; }

TEST(BackConstraint, SampleTrajectoriesDoNotTear) {
  motion::DatasetOptions dopt;
  dopt.every = 2;
  motion::Dataset data = motion::build_dataset(motion::sample_clips(), dopt);
  SgplvmOptions so;
  so.warn = quiet;
  TrainOptions to;
  to.optimizer_options.max_iterations = 300;
  PoseModel plain = train_pose_model(data, motion::EncodingKind::Continuous, so, to).model;
  to.back_constraints = true;
  PoseModel bc = train_pose_model(data, motion::EncodingKind::Continuous, so, to).model;
  const int steps = static_cast<int>(data.rows()) - static_cast<int>(data.segments.size());
  int t_plain = tears(plain), t_bc = tears(bc);
  EXPECT_LT(3 * t_bc, t_plain) << "tears: " << t_plain << " without, " << t_bc << " with back-constraints";
  EXPECT_LT(t_bc, steps / 10);
}

// The sparse model's back-constraints (M centres) at the samples' full rate.
TEST(BackConstraint, SparseSampleTrajectoriesDoNotTear) {
  motion::Dataset data = motion::build_dataset(motion::sample_clips(), {});
  SgplvmOptions so;
  so.warn = quiet;
  TrainOptions to;
  to.optimizer_options.max_iterations = 300;
  const ModelChoice sparse{ModelKind::Sparse, 60};
  PoseModel plain = train_pose_model(data, motion::EncodingKind::Continuous, so, to, sparse).model;
  to.back_constraints = true;
  PoseModel bc = train_pose_model(data, motion::EncodingKind::Continuous, so, to, sparse).model;
  ASSERT_EQ(bc.gp().kind(), gp::ModelKind::Sparse);
  const int steps = static_cast<int>(data.rows()) - static_cast<int>(data.segments.size());
  int t_plain = tears(plain), t_bc = tears(bc);
  std::printf("sparse, %d rows: tears %d without, %d with back-constraints\n", static_cast<int>(data.rows()), t_plain,
              t_bc);
  EXPECT_LT(3 * t_bc, t_plain) << "tears: " << t_plain << " without, " << t_bc << " with back-constraints";
  EXPECT_LT(t_bc, steps / 10);
}

}  // namespace
}  // namespace posemap::model
