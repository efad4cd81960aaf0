#include "gp/kernel.h"

namespace posemap::gp {

Eigen::MatrixXd squared_distances(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  // Direct differences rather than ‖a‖² + ‖b‖² − 2aᵀb: exact (no
  // cancellation) and exactly 0 on the diagonal (the training K relies on it).
  // q is small, so loop over the dimensions with whole-column array ops
  // (vectorised over A's rows).
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(A.rows(), B.rows());
  for (Eigen::Index k = 0; k < A.cols(); ++k) {
    const auto a = A.col(k).array();
    for (Eigen::Index j = 0; j < B.rows(); ++j) out.col(j).array() += (a - B(j, k)).square();
  }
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
