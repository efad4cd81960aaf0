// The training plan (model/train_plan.h): a run estimated over max_hours is
// refused with what would fit (fewer iterations, every K-th row, the sparse
// model), a memory refusal still comes first, and within the limit nothing
// changes.  Figures are relative to the plan's own estimate (this machine's
// measured GEMM rate), so the test holds on any machine.
#include "model/train_plan.h"

#include <gtest/gtest.h>

#include "base/error.h"

namespace posemap::model {
namespace {

// A bench-matrix-shaped run (76 features, 1000 iterations, one thread).
TrainRequest request(long long rows, gp::ModelKind kind) {
  TrainRequest r;
  r.rows = rows;
  r.features = 76;
  r.iterations = 1000;
  r.threads = 1;
  r.choice = {kind, 200};
  r.back_constraints = false;
  return r;
}

TrainRequest sparse_request() { return request(200000, gp::ModelKind::Sparse); }

TEST(TrainPlan, ARunOverMaxHoursIsRefusedWithWhatWouldFit) {
  TrainRequest r = sparse_request();
  const TrainPlan free = plan_training(r, 0);
  ASSERT_EQ(free.refusal, Refusal::None);
  const double hours = free.estimate.seconds / 3600.0;
  ASSERT_GT(hours, 0);
  r.max_hours = hours / 4;
  const TrainPlan plan = plan_training(r, 0);
  EXPECT_EQ(plan.refusal, Refusal::TooLong);
  EXPECT_NEAR(plan.estimate.seconds, free.estimate.seconds, 1e-9 * free.estimate.seconds);
  EXPECT_GE(plan.fits.iterations, 249);
  EXPECT_LE(plan.fits.iterations, 250);
  // The smallest K whose rows fit.
  ASSERT_GE(plan.fits.every, 2);
  auto seconds_every = [&](long long k) {
    return gp::estimate_training(gp::ModelKind::Sparse, (r.rows + k - 1) / k, r.features, r.latent_dim, 200,
                                 r.iterations, r.threads, false).seconds;
  };
  EXPECT_LE(seconds_every(plan.fits.every), r.max_hours * 3600);
  EXPECT_GT(seconds_every(plan.fits.every - 1), r.max_hours * 3600);
  EXPECT_FALSE(plan.fits.sparse);  // it is the sparse model already
  // A matrix (no --every) is not offered rows.
  r.advice.every = false;
  EXPECT_EQ(plan_training(r, 0).fits.every, 0);
  // Within the limit: no refusal.
  r.max_hours = 2 * hours;
  EXPECT_EQ(plan_training(r, 0).refusal, Refusal::None);
}

TEST(TrainPlan, ADenseRunOverMaxHoursIsOfferedTheSparseModel) {
  TrainRequest r = request(3000, gp::ModelKind::Dense);
  const TrainPlan free = plan_training(r, 0);
  const gp::TrainEstimate sparse =
      gp::estimate_training(gp::ModelKind::Sparse, r.rows, r.features, r.latent_dim, 200, r.iterations, 1, false);
  ASSERT_LT(sparse.seconds, free.estimate.seconds);
  r.max_hours = 0.5 * (sparse.seconds + free.estimate.seconds) / 3600.0;
  const TrainPlan plan = plan_training(r, 0);
  ASSERT_EQ(plan.refusal, Refusal::TooLong);
  ASSERT_TRUE(plan.fits.sparse);
  EXPECT_EQ(plan.fits.sparse->kind, gp::ModelKind::Sparse);
  EXPECT_LE(plan.fits.sparse->seconds, r.max_hours * 3600);
  // Not with dynamics (the sparse model has none).
  r.dynamics = true;
  r.choice.kind = gp::ModelKind::Auto;
  const TrainPlan dyn = plan_training(r, 0);
  ASSERT_EQ(dyn.refusal, Refusal::TooLong);
  EXPECT_FALSE(dyn.fits.sparse);
}

TEST(TrainPlan, MemoryIsRefusedBeforeTime) {
  TrainRequest r = sparse_request();
  r.choice = {gp::ModelKind::Dense, 200};
  r.max_hours = 1e-9;
  EXPECT_THROW(plan_training(r, std::uint64_t{1} << 30), Error);  // 200,000² doubles in 1 GiB
}

}  // namespace
}  // namespace posemap::model
