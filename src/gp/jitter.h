// Cholesky with jitter, shared by the dense model's objective and its caches.
#pragma once

#include <Eigen/Core>

#include <cmath>

#include "gp/linalg.h"

namespace posemap::gp::detail {

// Factors the lower triangle of `L` (holding K) in place.  When K is not
// numerically positive definite, adds jitter to the diagonal, starting at
// 1e-10 of its mean and growing tenfold up to 1e-1 of it, re-filling K from
// `refill`.  Returns the jitter added (0: none) or -1 when even that failed.
template <typename Refill>
double factor_with_jitter(Eigen::MatrixXd& L, Refill refill) {
  if (linalg::cholesky(L)) return 0.0;
  refill(L, 0.0);
  double mean_diag = L.diagonal().mean();
  if (!std::isfinite(mean_diag) || mean_diag <= 0) return -1.0;
  for (double jitter = 1e-10 * mean_diag; jitter <= 0.1 * mean_diag; jitter *= 10.0) {
    refill(L, jitter);
    if (linalg::cholesky(L)) return jitter;
  }
  return -1.0;
}

}  // namespace posemap::gp::detail
