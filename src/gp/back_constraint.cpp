#include "gp/back_constraint.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "base/error.h"
#include "gp/kernel.h"

namespace posemap::gp {

namespace {
// 1 / the median of the squared distances between distinct rows (D2 the
// rows' full distance matrix).
double median_width(const Eigen::MatrixXd& D2) {
  const Eigen::Index N = D2.rows();
  std::vector<double> d;
  d.reserve(static_cast<std::size_t>(N * (N - 1) / 2));
  for (Eigen::Index j = 0; j < N; ++j)
    for (Eigen::Index i = j + 1; i < N; ++i) d.push_back(D2(i, j));
  auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  if (!(*mid > 0)) fail("back-constraints: more than half of the pose pairs are identical");
  return 1.0 / *mid;
}

// Rows ⌊(j + ½) N / C⌋ for j < C.
std::vector<Eigen::Index> spread_rows(Eigen::Index N, Eigen::Index C) {
  std::vector<Eigen::Index> rows(static_cast<std::size_t>(C));
  for (Eigen::Index j = 0; j < C; ++j)
    rows[static_cast<std::size_t>(j)] = static_cast<Eigen::Index>((static_cast<double>(j) + 0.5) * static_cast<double>(N) /
                                                                  static_cast<double>(C));
  return rows;
}

Eigen::MatrixXd pick_rows(const Eigen::MatrixXd& Z, const std::vector<Eigen::Index>& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), Z.cols());
  for (std::size_t j = 0; j < rows.size(); ++j) out.row(static_cast<Eigen::Index>(j)) = Z.row(rows[j]);
  return out;
}
}  // namespace

BackConstraint::BackConstraint(const Eigen::MatrixXd& Z, double gamma) {
  const Eigen::Index N = Z.rows();
  if (N < 2) fail("back-constraints need at least 2 rows of data (got {})", N);
  if (!Z.allFinite()) fail("back-constraints: the data are not all finite");
  Eigen::MatrixXd D2 = squared_distances(Z, Z);
  if (gamma <= 0) gamma = median_width(D2);
  if (!std::isfinite(gamma)) fail("back-constraints: the kernel width is not finite");
  gamma_ = gamma;
  K_ = (-0.5 * gamma_ * D2.array()).exp().matrix();
}

BackConstraint BackConstraint::with_centres(const Eigen::MatrixXd& Z, Eigen::Index centres, double gamma) {
  const Eigen::Index N = Z.rows();
  if (centres >= N) return BackConstraint(Z, gamma);
  if (N < 2) fail("back-constraints need at least 2 rows of data (got {})", N);
  if (centres < 1) fail("back-constraints need at least one centre (got {})", centres);
  if (!Z.allFinite()) fail("back-constraints: the data are not all finite");
  if (gamma <= 0) {
    const Eigen::MatrixXd S = pick_rows(Z, spread_rows(N, std::min<Eigen::Index>(N, 1000)));
    gamma = median_width(squared_distances(S, S));
  }
  if (!std::isfinite(gamma)) fail("back-constraints: the kernel width is not finite");
  BackConstraint bc;
  bc.gamma_ = gamma;
  bc.square_ = false;
  bc.K_ = (-0.5 * gamma * squared_distances(Z, pick_rows(Z, spread_rows(N, centres))).array()).exp().matrix();
  return bc;
}

Eigen::MatrixXd BackConstraint::unit_columns(Eigen::MatrixXd Z) {
  for (Eigen::Index k = 0; k < Z.cols(); ++k) {
    const double sd = std::sqrt(Z.col(k).squaredNorm() / static_cast<double>(Z.rows()));
    if (sd > 0) Z.col(k) /= sd;
  }
  return Z;
}

Eigen::MatrixXd BackConstraint::weights_for(const Eigen::MatrixXd& X) const {
  const Eigen::Index N = K_.rows();
  if (!square_) {
    Eigen::MatrixXd G = K_.transpose() * K_;
    G.diagonal().array() += 1e-8 * G.diagonal().mean();
    Eigen::LDLT<Eigen::MatrixXd> ldlt(G);
    if (ldlt.info() != Eigen::Success) fail("back-constraints: the kernel matrix of the data cannot be factored");
    Eigen::MatrixXd A = ldlt.solve(K_.transpose() * X);
    if (!A.allFinite()) fail("back-constraints: no weights approach the start");
    return A;
  }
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
    const Eigen::Index N = K_.rows(), C = K_.cols(), na = C * q;
    const Eigen::VectorXd p = unwrap(z, q);
    if (!grad) return inner(p, nullptr);
    Eigen::VectorXd gp;
    const double v = inner(p, &gp);
    Eigen::Map<const Eigen::MatrixXd> gX(gp.data(), N, q);
    // ∂L/∂A = K_bcᵀ ∂L/∂X (K_bc itself when it is square and symmetric).
    const Eigen::MatrixXd gA = square_ ? Eigen::MatrixXd(K_ * gX) : Eigen::MatrixXd(K_.transpose() * gX);
    grad->resize(z.size());
    grad->head(na) = Eigen::Map<const Eigen::VectorXd>(gA.data(), na);
    grad->tail(z.size() - na) = gp.tail(gp.size() - N * q);
    return v;
  };
}

Eigen::VectorXd BackConstraint::unwrap(const Eigen::VectorXd& z, int q) const {
  const Eigen::Index N = K_.rows(), C = K_.cols(), na = C * q, nx = N * q;
  if (z.size() < na) fail("internal: {} back-constraint parameters given, at least {} expected", z.size(), na);
  Eigen::VectorXd p(nx + z.size() - na);
  Eigen::Map<const Eigen::MatrixXd> A(z.data(), C, q);
  Eigen::Map<Eigen::MatrixXd>(p.data(), N, q) = K_ * A;
  p.tail(z.size() - na) = z.tail(z.size() - na);
  return p;
}

}  // namespace posemap::gp
