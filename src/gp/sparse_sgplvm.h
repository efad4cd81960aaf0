// The sparse Scaled GPLVM (LatentGp kind "sparse"): the collapsed variational
// bound of Titsias (2009), as in GPy's SparseGPLVM, with M inducing inputs Z
// learned with the latent points, and the scales w, the priors on α, β, γ
// and the latent prior of the dense model (method.md §3).
//
// With K_uu = α(e^{−γ/2‖z_m − z_n‖²} + ε I) (ε: a fixed jitter), K_uf the
// M × N cross-kernel, Q = K_fu K_uu⁻¹ K_uf and Ŷ = Y W on the modelled columns:
//   L = D/2 ln|Q + β⁻¹I| + ½ tr((Q + β⁻¹I)⁻¹ Ŷ Ŷᵀ) + βD/2 tr(K_ff − Q)
//       + ½ Σ_i ‖x_i‖² + ln(α β γ) − N Σ_k ln w_k
// (plain mode: w = 1 and no ln(αβγ)).  It is the dense L_GP with K replaced
// by Q + β⁻¹I plus the trace term, which is zero when Z = X (M = N, ε = 0):
// then L equals the dense objective exactly.
//
// Computed through Ψ = K_uf K_fu and Φ = K_uf Ŷ (K_uu = L Lᵀ, A = L⁻¹ Ψ L⁻ᵀ,
// B = I + βA, S = K_uu + βΨ = L B Lᵀ):
//   ln|Q + β⁻¹I| = ln|B| − N ln β,   tr(K_uu⁻¹Ψ) = tr A,
//   tr((Q + β⁻¹I)⁻¹ŶŶᵀ) = β‖Ŷ‖² − β² tr(Φᵀ S⁻¹ Φ)      (Woodbury),
// so one evaluation is two passes over row chunks (Ψ, Φ; then ∂L/∂K_uf) at
// 3NM² + 4NMD flops and O(M³) in between; memory N·(M + D).  Chunks depend
// on N only and are reduced in order, so results are bit-identical for any
// thread count.
//
// Prediction, with P = K_uu⁻¹ − S⁻¹ and C = β S⁻¹ K_uf Y:
//   f(x) = μ + Cᵀ k_u(x),   σ²(x) = α + β⁻¹ − k_u(x)ᵀ P k_u(x)
// (GPy's SparseGP), O(M·(M + D)) per point whatever N.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "gp/latent_gp.h"
#include "gp/sgplvm.h"

namespace posemap::gp {

struct SparseOptions {
  int inducing = 200;     // M (at most N)
  double jitter = 1e-6;   // ε, relative to α, on K_uu's diagonal
  int kmeans_iterations = 25;
};

// The objective on fixed data; parameters [X (N·q, column-major), Z (M·q,
// column-major), ln α, ln β, ln γ, ln w (joint scales only)].  Holds
// workspace; evaluate() is not thread-safe (it runs its own threads).
class SparseSgplvmObjective {
 public:
  SparseSgplvmObjective(Eigen::MatrixXd centred, int latent_dim, int inducing, bool plain,
                        ScaleMode scales, double jitter, int threads = 1,
                        WarningSink warn = default_warning);

  int rows() const { return static_cast<int>(KY_.cols()); }
  int features() const { return static_cast<int>(KY_.rows()) - M_; }
  int inducing() const { return M_; }
  int latent_dim() const { return q_; }
  int parameter_count() const;
  // Rows per chunk (a function of N only).
  int chunk_rows() const { return chunk_; }
  void set_threads(int threads) { threads_ = threads < 1 ? 1 : threads; }

  double evaluate(const Eigen::VectorXd& params, Eigen::VectorXd* grad);
  double last_peer_objective() const { return last_E_; }
  const Eigen::VectorXd& last_log_scales() const { return last_lw_; }
  // As SgplvmObjective::set_stop: +inf between passes and chunks once *stop.
  void set_stop(const std::atomic<bool>* stop) { stop_ = stop; }
  int jitter_events() const { return jitter_events_; }

 private:
  Eigen::VectorXd ysq_;    // ‖Y_k‖²
  int q_, M_;
  bool plain_;
  ScaleMode scales_;
  double eps_;
  int threads_;
  int chunk_;
  WarningSink warn_;
  // [K_uf; Yᵀ] ((M + D) × N): pass 1 writes K_uf's rows; Yᵀ (the modelled
  // columns, centred) is set once and is the objective's only copy of the
  // data, so pass 2's ∂L/∂K_uf = [G | E] [K_uf; Yᵀ] is one product per chunk.
  Eigen::MatrixXd KY_;
  std::vector<Eigen::MatrixXd> part_psi_, part_phi_, part_gz_;
  std::vector<Eigen::Vector2d> part_sums_;
  Eigen::VectorXd last_lw_;
  double last_E_ = 0.0;
  int jitter_events_ = 0;
  const std::atomic<bool>* stop_ = nullptr;
  bool halted() const { return stop_ && stop_->load(std::memory_order_relaxed); }
  double inducing_factor(const Eigen::MatrixXd& Z, double alpha, double gamma, Eigen::MatrixXd& Kuu,
                         Eigen::MatrixXd& D2u, Eigen::MatrixXd& L);
  // The two passes over the rows (gp/sparse_objective.cpp).
  bool statistics(const Eigen::Ref<const Eigen::MatrixXd>& X, const Eigen::MatrixXd& Z, double alpha,
                  double gamma, Eigen::MatrixXd& Psi, Eigen::MatrixXd& Phi0);
  bool cross_gradient(const Eigen::Ref<const Eigen::MatrixXd>& X, const Eigen::MatrixXd& Z, double gamma,
                      const Eigen::MatrixXd& GE, Eigen::Ref<Eigen::MatrixXd> gX, Eigen::MatrixXd& gZ,
                      Eigen::Vector2d& sums);
};

class SparseSgplvm final : public GplvmBase {
 public:
  // The dense model's PCA start (Sgplvm's), inducing inputs by k-means on it.
  static SparseSgplvm initialise(const Eigen::MatrixXd& data, const SgplvmOptions& options,
                                 const SparseOptions& sparse);
  SparseSgplvm(GplvmData parts, Eigen::MatrixXd inducing, double jitter);
  // The prediction's caches as a binary model stores them (C = β S⁻¹ K_uf Y,
  // M × D, and F with P = FᵀF, M × M; docs/model-format.md, "Binary"): taken
  // as they are, so that loading does not pass over the N rows.
  struct Caches {
    Eigen::MatrixXd weights, variance_factor;
  };
  SparseSgplvm(GplvmData parts, Eigen::MatrixXd inducing, double jitter, Caches caches);
  SparseSgplvm(Eigen::VectorXd mean, Eigen::MatrixXd centred, Eigen::MatrixXd latent,
               Eigen::MatrixXd inducing, double log_alpha, double log_beta, double log_gamma,
               Eigen::VectorXd log_scales, bool plain, ScaleMode scales, std::vector<int> active_columns,
               double jitter);

  // Optimises X, Z, α, β, γ (and w).  Back-constraints are not offered
  // (their N × N kernel is what this model avoids): Error.
  TrainReport train(const TrainOptions& options = {});

  ModelKind kind() const override { return ModelKind::Sparse; }
  int inducing() const { return static_cast<int>(Z_.rows()); }
  const Eigen::MatrixXd& inducing_inputs() const { return Z_; }
  double jitter() const { return eps_; }

  double objective(int threads = 1) const;
  double peer_objective(int threads = 1) const;

  void predict(const Eigen::MatrixXd& X, Eigen::MatrixXd* features, Eigen::VectorXd* variance) const override;
  GridBasis grid_basis() const override;

  nlohmann::json to_json() const override;
  static SparseSgplvm from_json(const nlohmann::json& j);  // throws Error naming the field

  SparseSgplvmObjective objective_function(int threads = 1, WarningSink warn = default_warning) const;

 private:
  void check_parts() const;
  void refresh();
  // P, R and ‖F‖² from F (refresh, and a model loaded with its caches).
  void derive_from_factor();
  // The inducing inputs follow X in the parameter vector.
  const Eigen::MatrixXd* inducing_parameters() const override { return &Z_; }
  void adopt_parameters(const Eigen::VectorXd& p, Eigen::Index inducing_at, Eigen::Index trailing_at) override;

  Eigen::MatrixXd Z_;
  double eps_;
  // Caches for prediction.
  Eigen::MatrixXd C_;   // M × D: β S⁻¹ K_uf Y
  Eigen::MatrixXd F_;   // M × M: P = Fᵀ F
  Eigen::MatrixXd P_;   // M × M
  Eigen::MatrixXd R_;   // M × M lower: P = R Rᵀ (Rᵀ the R of F's QR)
  double p_norm_ = 0.0; // ‖F‖²_F ≥ ‖P‖₂
};

// k-means (Lloyd) of the rows of X into k centres, started from rows spread
// evenly through X (deterministic); empty clusters keep their centre.
Eigen::MatrixXd kmeans_rows(const Eigen::MatrixXd& X, int k, int iterations);

}  // namespace posemap::gp
