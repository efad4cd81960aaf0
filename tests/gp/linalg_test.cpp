// The OpenBLAS wrappers against Eigen's own dense algorithms, at sizes on
// both sides of the recursive inverse's leaf (24) and of its switch to
// dpotri (400).
#include "gp/linalg.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>

namespace posemap::gp {
namespace {

// An RBF kernel matrix of random latent points with a small noise term:
// the kind of matrix the objective factorises (condition number ~1e4-1e6).
Eigen::MatrixXd kernel_matrix(int n, unsigned seed) {
  std::srand(seed);
  Eigen::MatrixXd X = Eigen::MatrixXd::Random(n, 2) * 2.0;
  Eigen::MatrixXd K(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) K(i, j) = std::exp(-1.5 * (X.row(i) - X.row(j)).squaredNorm());
  K.diagonal().array() += 1e-3;
  return K;
}

TEST(Linalg, InverseFromCholeskyMatchesEigen) {
  linalg::set_threads(1);
  for (int n : {1, 2, 5, 24, 25, 49, 114, 399, 400, 401}) {
    SCOPED_TRACE(n);
    Eigen::MatrixXd K = kernel_matrix(n, static_cast<unsigned>(n));
    Eigen::MatrixXd L = K;
    ASSERT_TRUE(linalg::cholesky(L));
    Eigen::MatrixXd Kinv = L;
    linalg::inverse_from_cholesky(Kinv);
    linalg::symmetrize_from_lower(Kinv);
    Eigen::MatrixXd ref = K.ldlt().solve(Eigen::MatrixXd::Identity(n, n));
    double scale = ref.norm();
    EXPECT_LT((Kinv - ref).norm() / scale, 1e-9);
    // And K K⁻¹ = I to the conditioning's precision.
    EXPECT_LT((K * Kinv - Eigen::MatrixXd::Identity(n, n)).cwiseAbs().maxCoeff(), 1e-8 * K.norm() * scale);
  }
}

TEST(Linalg, CholeskyRejectsAnIndefiniteMatrix) {
  Eigen::MatrixXd A(2, 2);
  A << 1, 2, 2, 1;
  EXPECT_FALSE(linalg::cholesky(A));
}

}  // namespace
}  // namespace posemap::gp
