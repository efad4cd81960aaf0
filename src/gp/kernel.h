// The RBF + white-noise kernel of eq. (3):
//   k(x, x') = α exp(−γ/2 ‖x − x'‖²) + δ(x, x') β⁻¹.
#pragma once

#include <Eigen/Core>

namespace posemap::gp {

struct RbfKernel {
  double alpha = 1.0;  // signal variance α
  double beta = 1.0;   // noise precision β (the noise variance is β⁻¹)
  double gamma = 1.0;  // inverse squared length scale γ

  // k(x, x) = α + β⁻¹.
  double self() const { return alpha + 1.0 / beta; }
};

// ‖a_i − b_j‖² for rows a_i of A (M × q) and b_j of B (N × q): M × N, ≥ 0.
Eigen::MatrixXd squared_distances(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B);

// The noise-free part α exp(−γ/2 ‖a_i − b_j‖²): M × N.  The noise term is
// added only on the training covariance (δ(x, x') is 1 for the same point).
Eigen::MatrixXd rbf_cross(const RbfKernel& k, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B);

// K = α exp(−γ/2 ‖x_i − x_j‖²) + β⁻¹ I on the rows of X: N × N, full.
Eigen::MatrixXd rbf_train(const RbfKernel& k, const Eigen::MatrixXd& X);

}  // namespace posemap::gp
