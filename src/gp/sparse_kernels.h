// Internal to the sparse model (gp/sparse_sgplvm.cpp and
// gp/sparse_objective.cpp): the chunked kernels and the BLAS calls they
// share.  Not part of the library's interface.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <limits>
#include <vector>

#include "base/parallel.h"
#include "gp/linalg.h"
#include "gp/vector_kernels.h"

// CBLAS directly: the row blocks of Y are strided views (leading dimension
// N), which linalg.h's whole-matrix wrappers do not take.
#include <cblas.h>

namespace posemap::gp::sparse_detail {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr CBLAS_ORDER kColMajor = CblasColMajor;
constexpr CBLAS_TRANSPOSE kNoTrans = CblasNoTrans, kTrans = CblasTrans;
constexpr CBLAS_UPLO kLower = CblasLower;

// OpenBLAS at one thread for a scope (the chunk workers are the threads).
class BlasOneThread {
 public:
  BlasOneThread() : saved_(linalg::threads()) { linalg::set_threads(1); }
  ~BlasOneThread() { linalg::set_threads(saved_); }
  BlasOneThread(const BlasOneThread&) = delete;
  BlasOneThread& operator=(const BlasOneThread&) = delete;

 private:
  int saved_;
};

// At most 64 chunks of at least 256 rows: a function of N only.
inline int chunk_rows_for(Eigen::Index N) {
  return static_cast<int>(std::max<Eigen::Index>(256, (N + 63) / 64));
}

// K_uf columns [i0, i0 + n): α e^{−γ/2 ‖x_i − z_m‖²} into out (M × n,
// column stride ld ≥ M; M by default).
template <typename XMat>
void cross_kernel(const XMat& X, const Eigen::MatrixXd& Z, double alpha, double gamma, Eigen::Index i0,
                  Eigen::Index n, double* out, Eigen::Index ld = 0) {
  const Eigen::Index M = Z.rows(), q = Z.cols();
  if (ld == 0) ld = M;
  Eigen::VectorXd x(q);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index c = 0; c < q; ++c) x(c) = X(i0 + i, c);
    scaled_exp_sqdist(Z.data(), M, static_cast<int>(q), x.data(), M, -0.5 * gamma, alpha, out + i * ld);
  }
}

// K_uu = α (e^{−γ/2 d²} + ε I) (full), and d² (full).
inline void inducing_kernel(const Eigen::MatrixXd& Z, double alpha, double gamma, double eps, Eigen::MatrixXd& K,
                     Eigen::MatrixXd& D2) {
  const Eigen::Index M = Z.rows();
  D2.resize(M, M);
  for (Eigen::Index j = 0; j < M; ++j)
    D2.col(j) = (Z.rowwise() - Z.row(j)).rowwise().squaredNorm();
  K = alpha * (-0.5 * gamma * D2.array()).exp();
  K.diagonal().array() += alpha * eps;
}

// Lower Cholesky of K_uu with growing jitter (as the dense model's factor):
// returns the extra jitter added (0: none), −1 when even that failed.
inline double factor_uu(const Eigen::MatrixXd& K, Eigen::MatrixXd& L) {
  L = K;
  if (linalg::cholesky(L)) return 0.0;
  const double mean_diag = K.diagonal().mean();
  if (!std::isfinite(mean_diag) || mean_diag <= 0) return -1.0;
  for (double j = 1e-8 * mean_diag; j <= 0.1 * mean_diag; j *= 10.0) {
    L = K;
    L.diagonal().array() += j;
    if (linalg::cholesky(L)) return j;
  }
  return -1.0;
}

// op(A) op(B) · alpha by OpenBLAS (Eigen's products without -march run the
// M × M algebra at SSE2 speed).
inline Eigen::MatrixXd product(const Eigen::MatrixXd& A, bool ta, const Eigen::MatrixXd& B, bool tb,
                               double alpha = 1.0) {
  const Eigen::Index m = ta ? A.cols() : A.rows(), k = ta ? A.rows() : A.cols();
  const Eigen::Index n = tb ? B.rows() : B.cols();
  Eigen::MatrixXd C(m, n);
  if (m == 0 || n == 0) return C;
  if (k == 0) return C.setZero();
  cblas_dgemm(kColMajor, ta ? kTrans : kNoTrans, tb ? kTrans : kNoTrans, static_cast<int>(m), static_cast<int>(n),
              static_cast<int>(k), alpha, A.data(), static_cast<int>(A.rows()), B.data(),
              static_cast<int>(B.rows()), 0.0, C.data(), static_cast<int>(m));
  return C;
}

// L⁻¹ X L⁻ᵀ (transpose = false) or L⁻ᵀ X L⁻¹ (true) for a symmetric X and
// lower-triangular L, by two triangular solves: T = L⁻¹X, then L⁻¹Tᵀ (and the
// same with L⁻ᵀ).  Symmetrised against rounding.
inline Eigen::MatrixXd congruence(const Eigen::MatrixXd& L, const Eigen::MatrixXd& X, bool transpose) {
  Eigen::MatrixXd T = X;
  linalg::solve_lower(L, T, transpose);
  Eigen::MatrixXd R = T.transpose();
  linalg::solve_lower(L, R, transpose);
  return 0.5 * (R + R.transpose());
}

inline Eigen::MatrixXd lower_inverse(const Eigen::MatrixXd& L) {
  Eigen::MatrixXd I = Eigen::MatrixXd::Identity(L.rows(), L.cols());
  linalg::solve_lower(L, I, false);
  return I.triangularView<Eigen::Lower>();
}

}  // namespace posemap::gp::sparse_detail
