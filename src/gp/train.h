// Training a latent GP on a feature matrix, dense or sparse as chosen
// (gp/train_estimate.h): the PCA start, then the optimiser.  The layers
// above (model/, the CLI) call this instead of picking an implementation.
#pragma once

#include <Eigen/Core>

#include <memory>

#include "gp/latent_gp.h"
#include "gp/sgplvm.h"
#include "gp/train_estimate.h"

namespace posemap::gp {

struct TrainedGp {
  std::shared_ptr<const LatentGp> gp;
  TrainReport report;
};

// 0 iterations keep the start, and the report then holds its objective.
TrainedGp train_latent_gp(const Eigen::MatrixXd& features, const SgplvmOptions& model_options,
                          const TrainOptions& train_options, const ModelChoice& choice);

}  // namespace posemap::gp
