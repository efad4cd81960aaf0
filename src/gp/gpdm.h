// GPDM dynamics (Wang, Fleet and Hertzmann, PAMI 2008; method.md §3.1): a
// Gaussian-process prior on each clip's latent trajectory, x_t = g(z_t) + n
// with z_t = x_{t-1} (first order) or [x_{t-1}, x_{t-2}] (second order), one
// GP g over the transitions of every clip (a clip's first `order` points
// have the unit Gaussian prior instead; nothing links two clips).
//
// Kernel (M7), hyperparameters θ = (θ1, θ2, θ3, θ4) optimised as ln θ:
//   k_d(z, z') = θ1 exp(−θ2/2 ‖z − z'‖²) + θ3 zᵀz' + θ4⁻¹ δ(z, z')
// Term added to the objective (M8), with Z (M × p) the transitions' inputs
// and X_o (M × q) their outputs:
//   L_dyn = λ [q/2 ln|K_d| + ½ tr(K_d⁻¹ X_o X_oᵀ)] + ½ Σ_{first points} ‖x‖² + Σ_k ln θ_k
// λ = 1, or D/q for the balanced GPDM (Urtasun, Fleet and Fua 2006).  It
// replaces the unit Gaussian prior ½ Σ_i ‖x_i‖² of (M1).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace posemap::gp {

inline constexpr int kDynamicsParameters = 4;  // ln θ1 .. ln θ4

// What `posemap train --dynamics` asks for.
struct DynamicsOptions {
  int order = 0;          // 0: no dynamics; 1 or 2
  bool balanced = false;  // λ = D/q instead of 1
  // Rows of each clip in row order (the model's segments); empty: one clip
  // of all rows.
  std::vector<int> clip_rows;
};

// "none", "1", "2", "1-balanced" / "2-balanced" (throws Error otherwise).
DynamicsOptions parse_dynamics(const std::string& spec);
// The same words back ("none", "2-balanced", ...).
std::string dynamics_name(int order, bool balanced);

// The start of ln θ: a smooth map with a noise variance of 1/100 of the
// PCA start's unit latent variance.
Eigen::VectorXd default_dynamics_parameters();

// The transitions of the clips: which latent rows are each transition's
// output and inputs, and which rows start a clip.
struct Transitions {
  std::vector<int> output;           // M rows: x_t
  std::vector<std::vector<int>> in;  // M × order rows: x_{t-1}, x_{t-2}
  std::vector<int> first;            // the clips' first `order` rows
};
// Throws Error when the clip rows do not add up to `rows` or no clip is
// longer than `order`.
Transitions make_transitions(const std::vector<int>& clip_rows, int rows, int order);

// L_dyn of (M8) and its gradient, on N × q latent points.
class GpdmPrior {
 public:
  GpdmPrior(const DynamicsOptions& options, int rows, int latent_dim, double lambda);

  int order() const { return order_; }
  double lambda() const { return lambda_; }
  int transitions() const { return static_cast<int>(t_.output.size()); }
  // L_dyn; when gX / gtheta are given, ∂L_dyn/∂X is ADDED to *gX (N × q)
  // and ∂L_dyn/∂ln θ written to *gtheta (4).  +inf when K_d cannot be
  // factored or θ overflows.
  double evaluate(const Eigen::MatrixXd& X, const Eigen::VectorXd& log_theta, Eigen::MatrixXd* gX,
                  Eigen::VectorXd* gtheta) const;

 private:
  Transitions t_;
  int order_, q_;
  double lambda_;
};

// The trained dynamics: the mean prediction (M10) x̂_t = X_oᵀ K_d⁻¹ k_d(z_t)
// over the training transitions, and the file's "dynamics" object.
class GpdmDynamics {
 public:
  GpdmDynamics(int order, bool balanced, std::vector<int> clip_rows, Eigen::VectorXd log_theta,
               const Eigen::MatrixXd& latent);

  int order() const { return order_; }
  bool balanced() const { return balanced_; }
  const std::vector<int>& clip_rows() const { return clip_rows_; }
  const Eigen::VectorXd& log_theta() const { return log_theta_; }
  std::string name() const { return dynamics_name(order_, balanced_); }

  // The next point from the last `order` points (rows oldest first).
  Eigen::RowVectorXd predict_next(const Eigen::MatrixXd& history) const;
  // `steps` points following `history` (at least `order` rows), each from
  // the mean prediction of the ones before.
  Eigen::MatrixXd rollout(const Eigen::MatrixXd& history, int steps) const;
  // ∂x̂/∂z (q × order·q) of (M10) at the last `order` rows of `history`
  // (M11): columns [∂/∂x_{t-1}, ∂/∂x_{t-2}].
  Eigen::MatrixXd predict_jacobian(const Eigen::MatrixXd& history) const;

  nlohmann::json to_json() const;
  // Throws Error naming the field ("gp: field 'dynamics' ...").
  static GpdmDynamics from_json(const nlohmann::json& j, const Eigen::MatrixXd& latent);

 private:
  int order_;
  bool balanced_;
  std::vector<int> clip_rows_;
  Eigen::VectorXd log_theta_;
  Eigen::RowVectorXd input(const Eigen::MatrixXd& history) const;  // z from the last `order` rows
  Eigen::MatrixXd Z_;      // M × (order·q) training inputs
  Eigen::MatrixXd alpha_;  // K_d⁻¹ X_o (M × q)
};

// A latent path that follows the dynamics from the last row of `history` to
// `end` in `steps` steps (method.md §6.7, M12): x_1 .. x_{steps−1} minimise
//   E = Σ_{t=1}^{steps} ‖x_t − x̂_t‖²,  x̂_t the mean prediction (M10) from
// the `order` points before it (from `history` at the start), x_steps = end,
// by Levenberg–Marquardt from `init` (its (steps − 1) × q interior points).
struct DynamicsBridge {
  Eigen::MatrixXd points;     // steps × q: x_1 .. x_steps (the last is `end`)
  double energy = 0.0;        // E at the solution
  double start_energy = 0.0;  // E at `init`
  int iterations = 0;
};
// Throws Error for steps < 1, a history shorter than the order or shapes
// that do not match.
DynamicsBridge bridge_dynamics(const GpdmDynamics& dynamics, const Eigen::MatrixXd& history,
                               const Eigen::RowVectorXd& end, const Eigen::MatrixXd& init, int max_iterations = 60);
// E of (M12) for `points` (steps × q, x_1 .. x_steps) after `history`.
double bridge_energy(const GpdmDynamics& dynamics, const Eigen::MatrixXd& history, const Eigen::MatrixXd& points);

}  // namespace posemap::gp
