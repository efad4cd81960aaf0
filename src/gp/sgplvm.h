// The Scaled GPLVM of method.md §3 (Grochow et al. 2004): objective, analytic
// gradients, PCA initialisation, training with SCG or L-BFGS, reconstruction
// (eqs. 6-8), the height h(x), the inverse mapping and JSON.
//
// Objective minimised (scaled mode), on the centred data Y (N × D):
//   L_GP = D/2 ln|K| + ½ Σ_k w_k² Y_kᵀ K⁻¹ Y_k + ½ Σ_i ‖x_i‖² + ln(α β γ) − N Σ_k ln w_k
// Plain mode (`plain`, as GPy / GPc, for comparison with their figures):
//   E    = D/2 ln|K| + ½ tr(K⁻¹ Y Yᵀ) + ½ Σ_i ‖x_i‖²     (w = 1, no priors on α, β, γ)
// Parameters are optimised as [X (column-major), ln α, ln β, ln γ, ln w], and
// with GPDM dynamics (gp/gpdm.h, method.md §3.1) ln θ (4) last; the
// dynamics term (M8) then replaces the prior ½ Σ_i ‖x_i‖².
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gp/gpdm.h"
#include "gp/gplvm_base.h"
#include "gp/kernel.h"
#include "gp/latent_gp.h"
#include "gp/optimizer.h"

namespace posemap::gp {

using WarningSink = std::function<void(const std::string&)>;
// Prints "posemap: warning: ..." on stderr.
void default_warning(const std::string& message);

struct SgplvmOptions {
  int latent_dim = 2;  // q ≥ 1
  bool plain = false;
  ScaleMode scales = ScaleMode::Joint;
  // Start values (the peers' settings; in scaled mode the data are first
  // scaled to unit variance per column, w_k = 1/std_k, so they suit both).
  double init_alpha = 1.0;
  double init_gamma = 1.0;
  double init_beta = 7.38905609893065;  // β⁻¹ = e⁻²
  // GPDM dynamics on the clips' trajectories (dense model only).
  DynamicsOptions dynamics;
  WarningSink warn = default_warning;
};

// The objective on fixed data, for the optimisers and the tests.  Holds
// workspace; evaluate() is not thread-safe.
class SgplvmObjective {
 public:
  // `centred`: N × D, columns of mean zero.
  SgplvmObjective(Eigen::MatrixXd centred, int latent_dim, bool plain, ScaleMode scales,
                  WarningSink warn = default_warning);

  int rows() const { return static_cast<int>(Y_.rows()); }
  int features() const { return static_cast<int>(Y_.cols()); }
  int latent_dim() const { return q_; }
  bool plain() const { return plain_; }
  ScaleMode scales() const { return scales_; }
  // N·q + 3 (+ D with joint scales) (+ 4 with dynamics).
  int parameter_count() const;
  // Adds the dynamics term (M8); its ln θ are the last 4 parameters.
  void set_dynamics(GpdmPrior prior) { dyn_.emplace(std::move(prior)); }
  bool has_dynamics() const { return dyn_.has_value(); }

  // L_GP (or E in plain mode) and its gradient.  +inf where K cannot be
  // factored even with jitter or a parameter overflows.
  double evaluate(const Eigen::VectorXd& params, Eigen::VectorXd* grad);
  // While set, evaluate() gives up between its stages (each one BLAS call
  // or a block of columns) once *stop is true, returning +inf: Ctrl-C waits
  // for at most one of those, not a whole evaluation.
  void set_stop(const std::atomic<bool>* stop) { stop_ = stop; }
  // E (the peers' form, with W² in the data term) at the last evaluation.
  double last_peer_objective() const { return last_E_; }
  // ln w at the last evaluation (the closed form in Profile mode).
  const Eigen::VectorXd& last_log_scales() const { return last_lw_; }
  // Jitter added to K's diagonal at the last evaluation (0: none).
  double last_jitter() const { return last_jitter_; }
  int jitter_events() const { return jitter_events_; }

 private:
  Eigen::MatrixXd Y_;
  int q_;
  bool plain_;
  ScaleMode scales_;
  WarningSink warn_;
  std::optional<GpdmPrior> dyn_;
  // Workspace.
  Eigen::MatrixXd D2_, Kf_, L_, B_, A_, G_;
  Eigen::VectorXd last_lw_;
  double last_E_ = 0.0, last_jitter_ = 0.0;
  int jitter_events_ = 0;
  const std::atomic<bool>* stop_ = nullptr;
  bool halted() const { return stop_ && stop_->load(std::memory_order_relaxed); }
  double factor_kernel(const Eigen::Map<const Eigen::MatrixXd>& X, double alpha, double gamma, double noise);
};

// Auto: SCG for the dense model (the paper's), L-BFGS for the sparse one,
// where it reaches a lower objective in a fifth of SCG's time (bench_gp
// --sparse-train: N = 20,000 in 182 iterations, 37 s, against 1000 SCG
// iterations, 186 s, that stop higher).
enum class OptimizerKind { Auto, Scg, Lbfgs };
OptimizerKind parse_optimizer_name(const std::string& name);  // "auto", "scg", "lbfgs"; throws Error
const char* optimizer_name(OptimizerKind kind);

struct TrainOptions {
  OptimizerKind optimizer = OptimizerKind::Auto;
  OptimizerOptions optimizer_options;
  // OpenBLAS threads; 0: by problem size (linalg::set_threads: 1 below
  // N = 400, else 2).  Nothing is random; results are bit-identical for the
  // same data, options and thread count on the same CPU type (OpenBLAS picks
  // its kernels by CPU, so another CPU may differ in the last bits).
  int threads = 0;
  // Back-constraints (gp/back_constraint.h): X = K_bc A while training, over
  // the modelled columns standardised to unit variance.  γ_bc ≤ 0: one over
  // the median squared distance between two poses.
  bool back_constraints = false;
  double back_constraint_gamma = 0.0;
  // Checkpoints (`posemap train --checkpoint`): after an iteration at least
  // `checkpoint_seconds` after the last one, `checkpoint` gets a copy of the
  // model (dense or sparse) at the current point.
  std::function<void(std::shared_ptr<const LatentGp>)> checkpoint;
  double checkpoint_seconds = 0.0;
};

// A training run: the optimiser's summary (objective = L_GP, or E in plain
// mode) and the model's own figures.
struct TrainReport : RunSummary {
  OptimizerKind optimizer = OptimizerKind::Scg;  // the one that ran (never Auto)
  double peer_objective = 0.0;  // E = D/2 ln|K| + ½ tr(K⁻¹ Y W² Yᵀ) + ½ Σ‖x_i‖²
  double initial_objective = 0.0;
  double seconds = 0.0;
};

// The start of training (shared by the dense and the sparse model): the
// centred data, the active columns, the initial scales and α, β, γ, and the
// PCA latent points of Sgplvm::initialise.
GplvmData pca_start(const Eigen::MatrixXd& data, const SgplvmOptions& options);

// The dense model (LatentGp kind "dense").
class Sgplvm final : public GplvmBase {
 public:
  // PCA initialisation (X = Y_s U Λ^(-1/2), unit variance per latent column,
  // of the data scaled by the initial w); throws Error on unusable data.
  static Sgplvm initialise(const Eigen::MatrixXd& data, const SgplvmOptions& options = {});
  // Builds a model from its parts (from JSON, or after training).
  explicit Sgplvm(GplvmData parts);
  Sgplvm(Eigen::VectorXd mean, Eigen::MatrixXd centred, Eigen::MatrixXd latent, double log_alpha,
         double log_beta, double log_gamma, Eigen::VectorXd log_scales, bool plain,
         ScaleMode scales, std::vector<int> active_columns = {});

  // Optimises X, α, β, γ (and w) from the current state.
  TrainReport train(const TrainOptions& options = {});

  ModelKind kind() const override { return ModelKind::Dense; }
  // K⁻¹Y (N × D), for callers that batch f(x) themselves (the pose maps' grid).
  const Eigen::MatrixXd& kinv_y() const { return KinvY_; }
  // K⁻¹ (N × N, both triangles), for the same (gp/grid_predict.h).
  const Eigen::MatrixXd& kinv() const { return Kinv_; }
  // The lower Cholesky factor L of K = LLᵀ (lower triangle; the upper one is
  // not meaningful): σ²(x) = k(x,x) − ‖L⁻¹k_x‖², better conditioned than K⁻¹.
  const Eigen::MatrixXd& cholesky_factor() const { return L_; }
  const GpdmDynamics* dynamics() const override { return dynamics_ ? &*dynamics_ : nullptr; }
  // Trains with GPDM dynamics from now on (order 0: without), ln θ at the
  // start values unless the model already has dynamics of that kind.
  void set_dynamics(const DynamicsOptions& options);

  // L_GP and E at the current parameters.
  double objective() const;
  double peer_objective() const;

  // f(x) (M × D, the mean added back) and σ²(x) (M) at the rows of X, eqs. (6)-(8).
  void predict(const Eigen::MatrixXd& X, Eigen::MatrixXd* features, Eigen::VectorXd* variance) const override;
  // The training points, K⁻¹Y, K⁻¹ and K's Cholesky factor.
  GridBasis grid_basis() const override;

  // Full precision; no "kind" field (the format of every file before the
  // sparse model, which gp_from_json reads as dense).
  nlohmann::json to_json() const override;
  static Sgplvm from_json(const nlohmann::json& j);    // throws Error naming the field

  // The objective on this model's data (active columns), for tests and benchmarks.
  SgplvmObjective objective_function(WarningSink warn = default_warning) const;

 private:
  void refresh();  // recomputes the caches from X, α, β, γ
  // With dynamics, ln θ trail the parameter vector.
  Eigen::VectorXd trailing_parameters() const override;
  void adopt_parameters(const Eigen::VectorXd& p, Eigen::Index inducing_at, Eigen::Index trailing_at) override;
  // The projection's noise floor (gp/projection.h, projection_noise_floor).
  double projection_floor() const override;

  std::optional<GpdmDynamics> dynamics_;
  // Caches for prediction.
  Eigen::MatrixXd Kinv_;   // K⁻¹
  Eigen::MatrixXd KinvY_;  // K⁻¹ Y
  Eigen::MatrixXd L_;      // Cholesky factor of K (lower)
};

}  // namespace posemap::gp
