// GPDM dynamics through the model layer (method.md §3.1): trained on the
// built-in samples, the clips' latent trajectories have no long steps; the
// model file carries the dynamics (version 3) and files of versions 1 and 2
// still load.
#include <gtest/gtest.h>

#include <filesystem>

#include "base/atomic_file.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "motion/dataset.h"
#include "motion/samples.h"
#include "test_support.h"

namespace posemap::model {
namespace {

using namespace gp;
namespace fs = std::filesystem;

void quiet(const std::string&) {}

// Consecutive frames' latent steps longer than a tenth of the latent box's
// diagonal (the target), and the longest as a fraction of it.
int long_steps(const PoseModel& model, double* longest) {
  const Eigen::MatrixXd& X = model.latent();
  const double diag = (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm();
  int n = 0;
  *longest = 0;
  for (const auto& s : model.segments())
    for (int i = s.first_row; i + 1 < s.first_row + s.rows; ++i) {
      const double step = (X.row(i + 1) - X.row(i)).norm() / diag;
      *longest = std::max(*longest, step);
      if (step > 0.1) ++n;
    }
  return n;
}

PoseModel sample_model(int order, bool balanced, int iterations, bool back_constraints) {
  motion::DatasetOptions dopt;
  dopt.every = 2;
  motion::Dataset data = motion::build_dataset(motion::sample_clips(), dopt);
  SgplvmOptions so;
  so.warn = quiet;
  so.dynamics.order = order;
  so.dynamics.balanced = balanced;
  TrainOptions to;
  to.optimizer_options.max_iterations = iterations;
  to.back_constraints = back_constraints;
  return train_pose_model(data, motion::EncodingKind::Continuous, so, to).model;
}

TEST(GpdmModel, SampleTrajectoriesHaveNoLongSteps) {
  double longest = 0;
  // Back-constraints keep the clips in one piece, the dynamics make their
  // steps even (at 15 fps, 300 iterations: 7 long steps with
  // back-constraints alone, 34 with neither).
  PoseModel m = sample_model(1, true, 300, true);
  ASSERT_NE(m.gp().dynamics(), nullptr);
  // The dynamics run along each clip: one row count per segment.
  EXPECT_EQ(m.gp().dynamics()->clip_rows().size(), m.segments().size());
  EXPECT_EQ(long_steps(m, &longest), 0) << "longest step " << longest << " of the box diagonal";
}

TEST(GpdmModel, FileVersionThreeRoundTripsAndOlderFilesLoad) {
  PoseModel m = sample_model(1, false, 5, false);
  const fs::path dir = fs::temp_directory_path() / "posemap_gpdm_tests";
  fs::create_directories(dir);
  m.save(dir / "dyn.json");
  const nlohmann::json j = nlohmann::json::parse(read_file(dir / "dyn.json"));
  EXPECT_EQ(j["version"], 3);
  EXPECT_EQ(j["gp"]["dynamics"]["order"], 1);
  PoseModel back = PoseModel::load(dir / "dyn.json");
  ASSERT_NE(back.gp().dynamics(), nullptr);
  EXPECT_EQ(back.gp().dynamics()->log_theta(), m.gp().dynamics()->log_theta());
  const Eigen::MatrixXd h = m.latent().topRows(1);
  EXPECT_EQ(back.gp().dynamics()->predict_next(h), m.gp().dynamics()->predict_next(h));

  // Written by posemap before the dynamics (dense: version 1, sparse: 2).
  for (const char* name : {"model_v1.json", "model_v2.json"}) {
    PoseModel old = PoseModel::load(fs::path(POSEMAP_TEST_SOURCE_DIR) / "tests" / "model" / "data" / name);
    EXPECT_EQ(old.gp().dynamics(), nullptr) << name;
    EXPECT_EQ(old.gp().rows(), 8) << name;
    EXPECT_TRUE(old.pose_channels(old.latent().topRows(1)).allFinite()) << name;
  }
}

}  // namespace
}  // namespace posemap::model
