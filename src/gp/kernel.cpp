#include "gp/kernel.h"

namespace posemap::gp {

Eigen::MatrixXd squared_distances(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  // Direct differences rather than ‖a‖² + ‖b‖² − 2aᵀb: q is small, and this is
  // exact (no cancellation) and exactly 0 on the diagonal.
  Eigen::MatrixXd out(A.rows(), B.rows());
  for (Eigen::Index j = 0; j < B.rows(); ++j)
    for (Eigen::Index i = 0; i < A.rows(); ++i) out(i, j) = (A.row(i) - B.row(j)).squaredNorm();
  return out;
}

Eigen::MatrixXd rbf_cross(const RbfKernel& k, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  return k.alpha * (-0.5 * k.gamma * squared_distances(A, B).array()).exp().matrix();
}

Eigen::MatrixXd rbf_train(const RbfKernel& k, const Eigen::MatrixXd& X) {
  Eigen::MatrixXd K = rbf_cross(k, X, X);
  K.diagonal().array() += 1.0 / k.beta;
  return K;
}

}  // namespace posemap::gp
