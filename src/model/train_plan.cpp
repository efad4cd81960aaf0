#include "model/train_plan.h"

#include <fmt/format.h>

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
  return plan;
}

}  // namespace posemap::model
