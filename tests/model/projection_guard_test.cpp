// The joint guard of a sparse motion model (model/projection.h): it compares
// each frame with the kept training frames near it (gp::SparseStartIndex),
// never makes an answer worse in joint positions than x*(y) alone, and gives
// the same points on any number of threads.
#include "model/projection.h"

#include <gtest/gtest.h>

#include <memory>

#include "gp/sparse_sgplvm.h"
#include "motion/bvh.h"
#include "motion/compared_joints.h"
#include "motion/dataset.h"
#include "test_support.h"

namespace posemap::model {
namespace {

TEST(SparseJointGuard, NoWorseThanXStarAndTheSameOnAnyThreads) {
  std::vector<motion::Clip> clips;
  for (const char* name : {"walk.bvh", "jump_down.bvh", "climb_ladder.bvh"})
    clips.push_back(motion::read_bvh(posemap::testing::source_dir() / "samples" / name));
  const motion::Dataset data = motion::build_dataset(clips, {});
  motion::Encoding enc = motion::Encoding::fit(motion::EncodingKind::Continuous, data);
  const Eigen::MatrixXd Y = enc.encode(data);
  gp::SgplvmOptions so;
  so.warn = [](const std::string&) {};
  gp::SparseOptions sp;
  sp.inducing = 12;
  gp::SparseSgplvm g = gp::SparseSgplvm::initialise(Y, so, sp);
  gp::TrainOptions t;
  t.optimizer_options.max_iterations = 20;
  g.train(t);
  const PoseModel m(data.skeleton, data.frame_time, data.segments, enc, std::make_shared<const gp::SparseSgplvm>(g));
  // Unseen poses: midpoints of frames two apart.
  Eigen::MatrixXd Q(60, Y.cols());
  for (int i = 0; i < Q.rows(); ++i) Q.row(i) = 0.5 * (Y.row(5 * i) + Y.row(5 * i + 2));
  gp::ProjectOptions one;
  one.threads = 1;
  const PoseProjection alone = project_poses(m, Q, one, false);
  const PoseProjection guarded = project_poses(m, Q, one, true);
  for (int threads : {2, 3}) {
    gp::ProjectOptions o;
    o.threads = threads;
    const PoseProjection p = project_poses(m, Q, o, true);
    EXPECT_TRUE(p.latent == guarded.latent) << threads << " threads";
    EXPECT_EQ(p.from_training, guarded.from_training);
    EXPECT_EQ(p.polished, guarded.polished);
  }
  // Joint error of each answer against x*(y)'s.
  motion::ComparedJoints joints(m.skeleton());
  auto joint_error = [&](const Eigen::MatrixXd& X, Eigen::Index r) {
    Eigen::MatrixXd F;
    m.predict(X.row(r), &F, nullptr);
    Eigen::MatrixX3d a, b;
    const Eigen::RowVectorXd pa = m.encoding().decode_pose(F.row(0)), pb = m.encoding().decode_pose(Q.row(r));
    joints.positions(pa.data(), a);
    joints.positions(pb.data(), b);
    return (a - b).squaredNorm();
  };
  double sum_alone = 0, sum_guarded = 0;
  for (Eigen::Index r = 0; r < Q.rows(); ++r) {
    const double ea = joint_error(alone.latent, r), eg = joint_error(guarded.latent, r);
    EXPECT_LE(eg, ea * (1 + 1e-9) + 1e-12) << "row " << r;
    sum_alone += ea;
    sum_guarded += eg;
  }
  EXPECT_GT(guarded.polished + guarded.from_training, 0);
  EXPECT_LT(sum_guarded, sum_alone);
}

}  // namespace
}  // namespace posemap::model
