// What the dense (gp/sgplvm.h) and the sparse (gp/sparse_sgplvm.h) Scaled
// GPLVM share: the data and parameters of method.md §3 (μ, the centred
// data Y, the latent points X, ln α, ln β, ln γ, ln w, plain or scaled mode,
// the scale mode and the modelled columns), their checks, accessors, JSON
// fields and the kernel part of the parameter vector.  Each model adds its
// own caches, prediction and training.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cmath>
#include <vector>

#include "gp/latent_gp.h"

namespace posemap::gp {

// How the scales w are found in scaled mode.
enum class ScaleMode {
  Joint,    // ln w in the parameter vector, optimised with X, α, β, γ (default)
  Profile,  // w at its closed-form optimum w_k² = N / Y_kᵀK⁻¹Y_k at every
            // evaluation (w profiled out; by the envelope theorem the
            // gradient for X, α, β, γ is the joint one at that w)
};

// The shared parts, as built (from training or JSON) before a model holds them.
struct GplvmData {
  Eigen::VectorXd mean;
  Eigen::MatrixXd centred, latent;
  double log_alpha = 0, log_beta = 0, log_gamma = 0;
  Eigen::VectorXd log_scales;
  bool plain = false;
  ScaleMode scales = ScaleMode::Joint;
  std::vector<int> active;  // empty: every column

  // The shared fields of a model's "gp" object (docs/model-format.md), read
  // and checked (Error naming the field); GplvmBase::fields_json writes them.
  static GplvmData from_json(const nlohmann::json& j);
};

// A matrix as an array of rows, and back (throws Error naming field, row and
// entry; "gp: field 'latent' row 3 entry 1 is not a number").
nlohmann::json rows_json(const Eigen::MatrixXd& m);
Eigen::MatrixXd matrix_from_json(const nlohmann::json& j, const char* name, Eigen::Index rows, Eigen::Index cols);

class GplvmBase : public LatentGp {
 public:
  int rows() const override { return static_cast<int>(Y_.rows()); }
  int features() const override { return static_cast<int>(Y_.cols()); }
  int latent_dim() const override { return static_cast<int>(X_.cols()); }
  bool plain() const override { return plain_; }
  // The columns the objective models (0-based).  In scaled mode a column
  // whose spread is below 1e-5 of the largest column's (standard deviation)
  // is left out: its scale would blow up on what is numerical noise.  Its
  // values are still reconstructed by f(x).
  const std::vector<int>& active_columns() const { return active_; }
  int modelled_features() const override { return static_cast<int>(active_.size()); }
  ScaleMode scale_mode() const { return scale_mode_; }
  const Eigen::MatrixXd& latent() const override { return X_; }
  const Eigen::VectorXd& mean() const override { return mean_; }
  const Eigen::MatrixXd& centred_data() const { return Y_; }
  double alpha() const override { return std::exp(log_alpha_); }
  double beta() const override { return std::exp(log_beta_); }
  double gamma() const override { return std::exp(log_gamma_); }
  Eigen::VectorXd scales() const override { return log_w_.array().exp(); }  // w (D)

  // The inverse mapping (gp/projection.h, project_features with `starts`).
  Eigen::MatrixXd project(const Eigen::MatrixXd& features, int starts = 3) const final;
  // −φ(x) of gp/projection.h for the pose y (uncentred) at x, with the
  // model's noise floor σ₀² (projection_floor), for tests.
  double projection_score(const Eigen::RowVectorXd& y, const Eigen::RowVectorXd& x) const final;

  // The parameter vector of the objective (on the active columns) and back:
  // X, then the model's inducing inputs (sparse), ln α, ln β, ln γ, ln w of
  // the active columns (joint scales), then its trailing parameters (the
  // dense model's dynamics, ln θ); matrices column-major.  `log_scales`
  // holds ln w of the active columns.
  Eigen::VectorXd parameters() const;
  void set_parameters(const Eigen::VectorXd& p, const Eigen::VectorXd& log_scales);

 protected:
  // The model's own parts of the parameter vector (see parameters()): its
  // inducing inputs (null: none) and trailing values.
  virtual const Eigen::MatrixXd* inducing_parameters() const { return nullptr; }
  virtual Eigen::VectorXd trailing_parameters() const { return {}; }
  // Takes them back from p (at the offsets given) once X and the kernel's
  // are set, and recomputes the caches.
  virtual void adopt_parameters(const Eigen::VectorXd& p, Eigen::Index inducing_at, Eigen::Index trailing_at) = 0;
  // σ₀² of the projection; 0: none.
  virtual double projection_floor() const { return 0.0; }

  // Checks that the parts agree (Error otherwise).
  explicit GplvmBase(GplvmData parts);

  // The modelled columns of Y (the objective's data).
  Eigen::MatrixXd active_data() const;
  // The predictive form over `points` (GridBasis), with this model's μ, α, γ and β⁻¹.
  GridBasis basis(const Eigen::MatrixXd& points, const Eigen::MatrixXd& weights, const Eigen::MatrixXd& quad,
                  double quad_norm) const;
  // The shared fields as a "gp" object, full precision (each model adds its own).
  nlohmann::json fields_json() const;

  Eigen::VectorXd mean_;
  Eigen::MatrixXd Y_;  // centred
  Eigen::MatrixXd X_;
  double log_alpha_, log_beta_, log_gamma_;
  Eigen::VectorXd log_w_;
  bool plain_;
  ScaleMode scale_mode_;
  std::vector<int> active_;

 private:
  // ln w of the active columns are parameters (scaled mode, joint scales).
  bool joint_scales() const { return !plain_ && scale_mode_ == ScaleMode::Joint; }
  // The kernel part of the parameter vector from index o: ln α, ln β, ln γ,
  // then with joint scales ln w of the active columns.
  Eigen::Index kernel_parameter_count() const { return 3 + (joint_scales() ? modelled_features() : 0); }
  void write_kernel_parameters(Eigen::VectorXd& p, Eigen::Index o) const;
  // ln α, ln β, ln γ from p at o, and ln w of the active columns from log_scales.
  void read_kernel_parameters(const Eigen::VectorXd& p, Eigen::Index o, const Eigen::VectorXd& log_scales);
};

}  // namespace posemap::gp
