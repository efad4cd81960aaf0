#include "model/train_plan.h"

#include <fmt/format.h>

#include <cmath>

namespace posemap::model {

TrainPlan plan_training(const TrainRequest& r, std::uint64_t available_memory) {
  TrainPlan plan;
  plan.choice = r.choice;
  if (r.resumed) {
    plan.choice.kind = *r.resumed;
    plan.reason = "the resumed model's";
  } else if (r.choice.kind != gp::ModelKind::Auto) {
    plan.reason = "as asked";
  } else if (r.dynamics) {
    plan.reason = "dynamics need it";
  } else {
    plan.reason = r.rows > gp::kSparseAboveRows ? fmt::format("more than {} rows", gp::kSparseAboveRows)
                                                : fmt::format("at most {} rows", gp::kSparseAboveRows);
  }
  plan.choice.kind = gp::resolve_model_kind(plan.choice, r.rows, r.dynamics);
  const bool dense = plan.choice.kind == gp::ModelKind::Dense;
  if (!dense && r.dynamics) {
    plan.refusal = Refusal::SparseDynamics;
    return plan;
  }
  if (dense && r.dynamics && r.dense_max_rows > 0 && r.rows > r.dense_max_rows) {
    plan.refusal = Refusal::DenseCeiling;
    return plan;
  }
  plan.estimate = gp::estimate_training(plan.choice.kind, r.rows, r.features, r.latent_dim, plan.choice.inducing,
                                        r.iterations, r.threads, r.back_constraints);
  gp::FitAdvice advice = r.advice;
  advice.sparse = advice.sparse && !r.dynamics && !r.resumed;
  gp::check_fits(plan.estimate, available_memory, r.latent_dim, advice);
  const double limit = r.max_hours * 3600.0;
  if (r.max_hours > 0 && plan.estimate.seconds > limit) {
    plan.refusal = Refusal::TooLong;
    const double ratio = plan.estimate.seconds / limit;
    plan.fits.iterations = static_cast<int>(std::floor(r.iterations / ratio));
    // The smallest K whose every-K-th rows the estimate puts within the
    // limit (the same kind of GP), while rows are left.
    for (long long k = 2; advice.every && k <= 4096 && r.rows / k >= 2; ++k) {
      const gp::TrainEstimate e = gp::estimate_training(plan.choice.kind, (r.rows + k - 1) / k, r.features, r.latent_dim,
                                                        plan.choice.inducing, r.iterations, r.threads, r.back_constraints);
      if (e.seconds <= limit) {
        plan.fits.every = static_cast<int>(k);
        break;
      }
    }
    if (dense && advice.sparse) {  // not with dynamics, nor resumed (advice above)
      const gp::TrainEstimate sparse = gp::estimate_training(gp::ModelKind::Sparse, r.rows, r.features, r.latent_dim,
                                                             r.choice.inducing, r.iterations, r.threads, r.back_constraints);
      if (sparse.seconds <= limit) plan.fits.sparse = sparse;
    }
  }
  return plan;
}

}  // namespace posemap::model
