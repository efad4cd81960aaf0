// Ctrl-C while training (issue 14): a stop flag shared by the optimiser and
// the objective ends an evaluation between its stages and training returns
// the best point so far, for the dense and the sparse model alike.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>

#include "gp/sgplvm.h"
#include "gp/sparse_sgplvm.h"
#include "gp_test_data.h"

namespace posemap::gp {
namespace {

using posemap::testing::synthetic_data;

void quiet(const std::string&) {}

SgplvmObjective objective_of(const Sgplvm& m) { return m.objective_function(quiet); }
SparseSgplvmObjective objective_of(const SparseSgplvm& m) { return m.objective_function(1, quiet); }

template <typename Model>
void check_stops(Model m) {
  std::atomic<bool> stop{false};
  // An objective given a raised flag gives up (+inf) instead of finishing.
  auto f = objective_of(m);
  const Eigen::VectorXd p = m.parameters();
  Eigen::VectorXd g;
  const double whole = f.evaluate(p, &g);
  ASSERT_TRUE(std::isfinite(whole));
  stop = true;
  f.set_stop(&stop);
  EXPECT_TRUE(std::isinf(f.evaluate(p, &g)));
  EXPECT_TRUE(std::isinf(f.evaluate(p, nullptr)));
  f.set_stop(nullptr);
  EXPECT_EQ(f.evaluate(p, nullptr), f.evaluate(p, nullptr));

  // Raised before training: nothing moves, and it is not an error.
  TrainOptions t;
  t.optimizer_options.max_iterations = 50;
  t.optimizer_options.stop = &stop;
  Model before = m;
  TrainReport r = m.train(t);
  EXPECT_EQ(r.reason, StopReason::Stopped);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_TRUE(m.latent() == before.latent());
  EXPECT_TRUE(std::isfinite(r.objective));

  // Raised during iteration 10 (as a signal handler would): training ends
  // there with a finite objective below the start, and the model holds it.
  stop = false;
  t.optimizer_options.callback = [&](const IterationInfo& info) {
    if (info.iteration == 10) stop = true;
    return true;
  };
  r = m.train(t);
  EXPECT_EQ(r.reason, StopReason::Stopped);
  EXPECT_EQ(r.iterations, 10);
  EXPECT_LT(r.objective, r.initial_objective);
  EXPECT_NEAR(m.objective(), r.objective, 1e-9 * std::abs(r.objective));
}

TEST(StopFlag, DenseObjectiveAndTrainingGiveUpWhenAsked) {
  SgplvmOptions o;
  o.warn = quiet;
  check_stops(Sgplvm::initialise(synthetic_data(80, 5), o));
}

TEST(StopFlag, SparseObjectiveAndTrainingGiveUpWhenAsked) {
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 12;
  check_stops(SparseSgplvm::initialise(synthetic_data(600, 5), o, so));
}

// A checkpoint carries the model at the current point, of the model's own kind.
TEST(StopFlag, SparseCheckpointsHoldTheCurrentSparseModel) {
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 10;
  SparseSgplvm m = SparseSgplvm::initialise(synthetic_data(100, 4), o, so);
  TrainOptions t;
  t.optimizer_options.max_iterations = 6;
  t.checkpoint_seconds = 0.0;  // after every iteration
  int seen = 0;
  double last_objective = 0.0;
  t.checkpoint = [&](std::shared_ptr<const LatentGp> g) {
    ASSERT_EQ(g->kind(), gp::ModelKind::Sparse);
    last_objective = dynamic_cast<const SparseSgplvm&>(*g).objective();
    ++seen;
  };
  TrainReport r = m.train(t);
  EXPECT_EQ(seen, r.iterations);
  EXPECT_NEAR(last_objective, r.objective, 1e-9 * std::abs(r.objective));
}

}  // namespace
}  // namespace posemap::gp
