// The GP of a pose model, as the layers above see it: a latent-variable GP
// with the RBF + noise kernel of eq. (3) and the scales w of method.md §3,
// trained on N rows, that predicts f(x) and σ²(x) at latent points, gives the
// height h(x), maps poses back to latent points and writes itself as JSON.
//
// Two implementations fill it: the dense Scaled GPLVM (gp/sgplvm.h, O(N³))
// and the sparse one with M inducing inputs (gp/sparse_sgplvm.h, O(N·M²)).
// Both predict in the same form,
//   f(x)  = μ + Σ_i k(x, p_i) W_i
//   σ²(x) = α + β⁻¹ − Σ_ij k(x, p_i) P_ij k(x, p_j)
// over a set of points p (the training latent points, or the inducing
// inputs); GridBasis hands that form to the tiled grid prediction
// (gp/grid_predict.h), so a grid cell costs O(|p|·(|p| + D)) at most.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <memory>
#include <string>

#include "gp/gpdm.h"
#include "gp/kernel.h"
#include "gp/model_kind.h"

namespace posemap::gp {

// The predictive form above, for gp/grid_predict.h.  Pointers into the
// model, valid while it lives.
struct GridBasis {
  const Eigen::MatrixXd* points = nullptr;   // n × q, the p_i
  const Eigen::MatrixXd* weights = nullptr;  // n × D, the W_i
  const Eigen::MatrixXd* quad = nullptr;     // n × n symmetric P (both triangles)
  // Optional: a lower Cholesky factor L with P = (L Lᵀ)⁻¹ (the dense model's
  // K), for σ² = self − ‖L⁻¹k‖² when every point is kept.
  const Eigen::MatrixXd* cholesky = nullptr;
  // Optional: a lower triangular R with P = R Rᵀ (the sparse model's), for
  // σ² = self − ‖Rᵀk‖² when every point is kept: half the flops of kᵀPk.
  const Eigen::MatrixXd* quad_factor = nullptr;
  const Eigen::VectorXd* mean = nullptr;     // μ (D)
  double alpha = 1.0, gamma = 1.0;
  double noise = 1.0;      // β⁻¹, a lower bound of σ²
  double quad_norm = 1.0;  // an upper bound of ‖P‖₂ (for the truncation bound)
};

class LatentGp {
 public:
  virtual ~LatentGp() = default;

  // Dense or Sparse (model_kind_name: the model file's gp.kind).
  virtual ModelKind kind() const = 0;
  virtual int rows() const = 0;
  virtual int features() const = 0;
  // The columns the objective models (the D of h(x)).
  virtual int modelled_features() const = 0;
  virtual int latent_dim() const = 0;
  virtual bool plain() const = 0;
  virtual const Eigen::MatrixXd& latent() const = 0;  // N × q training points
  virtual const Eigen::VectorXd& mean() const = 0;    // μ (D)
  virtual double alpha() const = 0;
  virtual double beta() const = 0;
  virtual double gamma() const = 0;
  virtual Eigen::VectorXd scales() const = 0;  // w (D)
  RbfKernel kernel() const { return RbfKernel{alpha(), beta(), gamma()}; }
  // The GPDM dynamics trained with the model (method.md §3.1), or null.
  virtual const GpdmDynamics* dynamics() const { return nullptr; }

  // f(x) (M × D, the mean added back) and σ²(x) (M) at the rows of X, eqs. (6)-(8).
  virtual void predict(const Eigen::MatrixXd& X, Eigen::MatrixXd* features,
                       Eigen::VectorXd* variance) const = 0;
  // h(x) = −D/2 ln σ²(x) − ½‖x‖².
  virtual Eigen::VectorXd height(const Eigen::MatrixXd& X) const;
  // The inverse mapping of each row of `features` (uncentred, M × D), from the
  // latent points of the `starts` nearest training rows.
  virtual Eigen::MatrixXd project(const Eigen::MatrixXd& features, int starts = 3) const = 0;
  // Its score (the log-likelihood of the pose y at x), for tests.
  virtual double projection_score(const Eigen::RowVectorXd& y, const Eigen::RowVectorXd& x) const = 0;

  // The grid prediction hook (see GridBasis).
  virtual GridBasis grid_basis() const = 0;

  // Full precision; gp_from_json reads it back.
  virtual nlohmann::json to_json() const = 0;
};

// The model's "gp" object: "kind": "sparse" or "dense" (absent: dense, as
// every file before the sparse model).  Throws Error naming the field.
std::shared_ptr<const LatentGp> gp_from_json(const nlohmann::json& j);

}  // namespace posemap::gp
