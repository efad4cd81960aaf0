// Back-constraints (Lawrence and Quiñonero-Candela, ICML 2006), a training
// option: the latent points are a smooth function of the data,
//   x_i = Σ_j a_j k_bc(y_i, y_j),   i.e.  X = K_bc A,
// so poses that are close in data space stay close in latent space and a
// clip's trajectory does not tear into distant pieces (which the plain
// GPLVM allows: it only keeps distant poses apart, never close ones close).
// The optimiser moves A instead of X; by the chain rule
//   ∂L/∂A = K_bcᵀ ∂L/∂X,
// and every other parameter passes through unchanged.  The prior ½‖x_i‖²
// stays on the latent points.  The model keeps X = K_bc A.
//
// The dense model's K_bc is N × N (every row a centre).  The sparse model,
// which must not hold an N × N array, uses C centres instead
// (`with_centres`): K_bc(i, j) = k_bc(y_i, y_{c_j}) for C rows c_j spread
// evenly over the data, N × C, and A is C × q (docs/method.md §3.2).
#pragma once

#include <Eigen/Core>

#include "gp/optimizer.h"

namespace posemap::gp {

class BackConstraint {
 public:
  // K_bc = exp(−γ_bc/2 ‖z_i − z_j‖²) over the rows of Z (columns already on
  // comparable scales).  γ_bc ≤ 0 picks 1 / median_{i<j} ‖z_i − z_j‖², so the
  // kernel falls to e^(−1/2) at the median distance between two poses.
  explicit BackConstraint(const Eigen::MatrixXd& Z, double gamma = 0.0);
  // C centres: the rows ⌊(j + ½) N / C⌋, j < C (every row when C ≥ N, which
  // is the constructor above).  γ_bc ≤ 0 picks 1 / the median over the pairs
  // of at most 1,000 rows spread the same way, so no N² work either.
  static BackConstraint with_centres(const Eigen::MatrixXd& Z, Eigen::Index centres, double gamma = 0.0);
  // The data's columns at unit root-mean-square (the columns the models
  // hand in are centred), so no channel's units dominate the distances.
  static Eigen::MatrixXd unit_columns(Eigen::MatrixXd Z);

  double gamma() const { return gamma_; }
  Eigen::Index rows() const { return K_.rows(); }
  Eigen::Index centres() const { return K_.cols(); }
  const Eigen::MatrixXd& kernel() const { return K_; }
  // X = K_bc A.
  Eigen::MatrixXd latent(const Eigen::MatrixXd& A) const { return K_ * A; }
  // The A whose K_bc A is closest to X: (K_bc + λI)⁻¹ X with λ = 1e-8 of the
  // mean diagonal, which keeps the solve well posed for repeated poses; with
  // C < N centres the ridge least-squares fit (K_bcᵀK_bc + λI)⁻¹K_bcᵀX, which
  // smooths X (it cannot follow every row).
  Eigen::MatrixXd weights_for(const Eigen::MatrixXd& X) const;
  // An objective over [vec(A), rest] from one over [vec(X), rest], X N × q.
  ObjectiveFn wrap(ObjectiveFn inner, int q) const;
  // [vec(X), rest] from [vec(A), rest].
  Eigen::VectorXd unwrap(const Eigen::VectorXd& z, int q) const;

 private:
  BackConstraint() = default;
  Eigen::MatrixXd K_;
  double gamma_ = 0.0;
  bool square_ = true;  // every row a centre: K_bc symmetric
};

}  // namespace posemap::gp
