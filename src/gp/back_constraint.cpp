#include "gp/back_constraint.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "base/error.h"
#include "gp/kernel.h"

namespace posemap::gp {

BackConstraint::BackConstraint(const Eigen::MatrixXd& Z, double gamma) {
  const Eigen::Index N = Z.rows();
  if (N < 2) fail("back-constraints need at least 2 rows of data (got {})", N);
  if (!Z.allFinite()) fail("back-constraints: the data are not all finite");
  Eigen::MatrixXd D2 = squared_distances(Z, Z);
  if (gamma <= 0) {
    std::vector<double> d;
    d.reserve(static_cast<std::size_t>(N * (N - 1) / 2));
    for (Eigen::Index j = 0; j < N; ++j)
      for (Eigen::Index i = j + 1; i < N; ++i) d.push_back(D2(i, j));
    auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
    std::nth_element(d.begin(), mid, d.end());
    if (!(*mid > 0)) fail("back-constraints: more than half of the pose pairs are identical");
    gamma = 1.0 / *mid;
  }
  if (!std::isfinite(gamma)) fail("back-constraints: the kernel width is not finite");
  gamma_ = gamma;
  K_ = (-0.5 * gamma_ * D2.array()).exp().matrix();
}

Eigen::MatrixXd BackConstraint::weights_for(const Eigen::MatrixXd& X) const {
  const Eigen::Index N = K_.rows();
  Eigen::MatrixXd M = K_;
  M.diagonal().array() += 1e-8 * K_.diagonal().mean();
  Eigen::LDLT<Eigen::MatrixXd> ldlt(M);
  if (ldlt.info() != Eigen::Success) fail("back-constraints: the kernel matrix of the data cannot be factored");
  Eigen::MatrixXd A = ldlt.solve(X);
  if (!A.allFinite() || A.rows() != N) fail("back-constraints: no weights reproduce the start");
  return A;
}

ObjectiveFn BackConstraint::wrap(ObjectiveFn inner, int q) const {
  return [this, inner = std::move(inner), q](const Eigen::VectorXd& z, Eigen::VectorXd* grad) {
    const Eigen::Index N = K_.rows(), nx = N * q;
    Eigen::VectorXd p = unwrap(z, q);
    double v = inner(p, grad);
    if (grad) {
      // ∂L/∂A = K_bc ∂L/∂X (K_bc symmetric).
      Eigen::Map<const Eigen::MatrixXd> gX(grad->data(), N, q);
      Eigen::MatrixXd gA = K_ * gX;
      grad->head(nx) = Eigen::Map<const Eigen::VectorXd>(gA.data(), nx);
    }
    return v;
  };
}

Eigen::VectorXd BackConstraint::unwrap(const Eigen::VectorXd& z, int q) const {
  const Eigen::Index N = K_.rows(), nx = N * q;
  Eigen::VectorXd p = z;
  Eigen::Map<const Eigen::MatrixXd> A(z.data(), N, q);
  Eigen::MatrixXd X = K_ * A;
  p.head(nx) = Eigen::Map<const Eigen::VectorXd>(X.data(), nx);
  return p;
}

}  // namespace posemap::gp
