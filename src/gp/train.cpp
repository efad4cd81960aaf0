#include "gp/train.h"

#include "base/error.h"
#include "gp/sparse_sgplvm.h"

namespace posemap::gp {

namespace {

// Either model: train it, or with 0 iterations report the start's objective.
template <typename Model>
TrainedGp train_or_keep(Model g, const TrainOptions& options) {
  TrainedGp out;
  if (options.optimizer_options.max_iterations > 0) {
    out.report = g.train(options);
  } else {
    out.report.objective = g.objective();
    out.report.peer_objective = g.peer_objective();
    out.report.initial_objective = out.report.objective;
  }
  out.gp = std::make_shared<const Model>(std::move(g));
  return out;
}

}  // namespace

TrainedGp train_latent_gp(const Eigen::MatrixXd& features, const SgplvmOptions& model_options,
                          const TrainOptions& train_options, const ModelChoice& choice) {
  if (resolve_model_kind(choice, features.rows(), model_options.dynamics.order > 0) == ModelKind::Sparse) {
    if (model_options.dynamics.order > 0)
      fail("--dynamics needs the dense model (the sparse model has no dynamics term); add --model dense, or "
           "thin the rows with --every K ({} rows here)",
           features.rows());
    SparseOptions so;
    so.inducing = choice.inducing;
    return train_or_keep(SparseSgplvm::initialise(features, model_options, so), train_options);
  }
  return train_or_keep(Sgplvm::initialise(features, model_options), train_options);
}

}  // namespace posemap::gp
