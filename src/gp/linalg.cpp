#include "gp/linalg.h"

#include <algorithm>
#include <cstddef>
#include <thread>

// OpenBLAS's cblas.h (libopenblas-dev): CBLAS and its thread controls.
#include <cblas.h>

// LAPACK's Cholesky routines through the Fortran ABI (hidden string lengths):
// OpenBLAS exports them, and Debian has no C header for them without LAPACKE.
extern "C" {
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t);
void dpotri_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t);
}

namespace posemap::gp::linalg {

namespace {
constexpr CBLAS_ORDER kColMajor = CblasColMajor;
constexpr CBLAS_TRANSPOSE kNoTrans = CblasNoTrans, kTrans = CblasTrans;
constexpr CBLAS_UPLO kLower = CblasLower;
constexpr CBLAS_SIDE kLeft = CblasLeft, kRight = CblasRight;
constexpr CBLAS_DIAG kNonUnit = CblasNonUnit;
int as_int(Eigen::Index i) { return static_cast<int>(i); }

// Recursive halving (as in ReLAPACK) so nearly all the work is Level-3
// TRMM/SYRK; OpenBLAS's dpotri runs its small cases through Level-2 code and
// is 1.5-2.7× slower below N ≈ 400 (measured at N = 60-400, one thread).
// Leaves of 24 rows are done by plain loops.
constexpr int kLeaf = 24;

// The halves of an n × n lower-triangular block: [A 0; B C], A n1 × n1.
struct Halves {
  int n1, n2;
  double *A, *B, *C;
};
Halves halves(int n, double* a, int lda) {
  const int n1 = n / 2;
  return {n1, n - n1, a, a + n1, a + n1 + static_cast<std::ptrdiff_t>(n1) * lda};
}

// In place: lower-triangular L (n × n, leading dimension lda) → L⁻¹.
// [A 0; B C]⁻¹ = [A⁻¹ 0; −C⁻¹ B A⁻¹  C⁻¹].
void triangular_inverse(int n, double* a, int lda) {
  if (n <= kLeaf) {
    for (int j = 0; j < n; ++j) {
      a[j + j * lda] = 1.0 / a[j + j * lda];
      for (int i = j + 1; i < n; ++i) {
        double s = 0;
        for (int k = j; k < i; ++k) s += a[i + k * lda] * a[k + j * lda];
        a[i + j * lda] = -s / a[i + i * lda];
      }
    }
    return;
  }
  const auto [n1, n2, A, B, C] = halves(n, a, lda);
  triangular_inverse(n1, A, lda);
  triangular_inverse(n2, C, lda);
  cblas_dtrmm(kColMajor, kRight, kLower, kNoTrans, kNonUnit, n2, n1, 1.0, A, lda, B, lda);
  cblas_dtrmm(kColMajor, kLeft, kLower, kNoTrans, kNonUnit, n2, n1, -1.0, C, lda, B, lda);
}

// In place: lower-triangular M → the lower triangle of MᵀM.
// M = [A 0; B C]: MᵀM = [AᵀA + BᵀB  ·; CᵀB  CᵀC].
void lower_gram(int n, double* a, int lda) {
  if (n <= kLeaf) {
    for (int j = 0; j < n; ++j)
      for (int i = j; i < n; ++i) {
        double s = 0;
        for (int k = i; k < n; ++k) s += a[k + i * lda] * a[k + j * lda];
        a[i + j * lda] = s;
      }
    return;
  }
  const auto [n1, n2, A, B, C] = halves(n, a, lda);
  lower_gram(n1, A, lda);
  cblas_dsyrk(kColMajor, kLower, kTrans, n1, n2, 1.0, B, lda, 1.0, A, lda);
  cblas_dtrmm(kColMajor, kLeft, kLower, kTrans, kNonUnit, n2, n1, 1.0, C, lda, B, lda);
  lower_gram(n2, C, lda);
}
}  // namespace

void set_threads(int threads, int problem_size) {
  if (threads <= 0) {
    int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    threads = problem_size >= 400 ? std::min(hw, 2) : 1;
  }
  openblas_set_num_threads(threads);
}

int threads() { return openblas_get_num_threads(); }

std::string blas_core() {
  const char* name = openblas_get_corename();
  return name != nullptr ? name : "unknown";
}

bool cholesky(Eigen::MatrixXd& A) {
  int n = as_int(A.rows()), lda = std::max(1, as_int(A.outerStride())), info = 0;
  if (n == 0) return true;
  dpotrf_("L", &n, A.data(), &lda, &info, 1);
  return info == 0;
}

void inverse_from_cholesky(Eigen::MatrixXd& A) {
  int n = as_int(A.rows()), lda = std::max(1, as_int(A.outerStride())), info = 0;
  if (n == 0) return;
  if (n < 400) {
    // K⁻¹ = L⁻ᵀ L⁻¹.
    triangular_inverse(n, A.data(), lda);
    lower_gram(n, A.data(), lda);
    return;
  }
  dpotri_("L", &n, A.data(), &lda, &info, 1);
}

void solve_lower(const Eigen::MatrixXd& L, Eigen::MatrixXd& B, bool transpose) {
  if (B.size() == 0) return;
  cblas_dtrsm(kColMajor, kLeft, kLower, transpose ? kTrans : kNoTrans, kNonUnit, as_int(B.rows()),
              as_int(B.cols()), 1.0, L.data(), std::max(1, as_int(L.outerStride())), B.data(),
              std::max(1, as_int(B.outerStride())));
}

void syrk_lower(double alpha, const Eigen::MatrixXd& A, double beta, Eigen::MatrixXd& C) {
  if (C.size() == 0) return;
  cblas_dsyrk(kColMajor, kLower, kNoTrans, as_int(A.rows()), as_int(A.cols()), alpha, A.data(),
              std::max(1, as_int(A.outerStride())), beta, C.data(),
              std::max(1, as_int(C.outerStride())));
}

void symm_lower(const Eigen::MatrixXd& S, const Eigen::MatrixXd& B, Eigen::MatrixXd& C) {
  C.resize(S.rows(), B.cols());
  if (C.size() == 0) return;
  cblas_dsymm(kColMajor, kLeft, kLower, as_int(C.rows()), as_int(C.cols()), 1.0, S.data(),
              std::max(1, as_int(S.outerStride())), B.data(), std::max(1, as_int(B.outerStride())),
              0.0, C.data(), std::max(1, as_int(C.outerStride())));
}

void gemm(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& C) {
  C.resize(A.rows(), B.cols());
  if (C.size() == 0) return;
  cblas_dgemm(kColMajor, kNoTrans, kNoTrans, as_int(A.rows()), as_int(B.cols()), as_int(A.cols()),
              1.0, A.data(), std::max(1, as_int(A.outerStride())), B.data(),
              std::max(1, as_int(B.outerStride())), 0.0, C.data(),
              std::max(1, as_int(C.outerStride())));
}

void trmm_lower_transposed(const Eigen::MatrixXd& L, Eigen::MatrixXd& B) {
  if (B.size() == 0) return;
  cblas_dtrmm(kColMajor, kLeft, kLower, kTrans, kNonUnit, as_int(B.rows()), as_int(B.cols()), 1.0,
              L.data(), std::max(1, as_int(L.outerStride())), B.data(),
              std::max(1, as_int(B.outerStride())));
}

void gemm_tn(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& C) {
  C.resize(A.cols(), B.cols());
  if (C.size() == 0) return;
  if (A.rows() == 0) {
    C.setZero();
    return;
  }
  cblas_dgemm(kColMajor, kTrans, kNoTrans, as_int(A.cols()), as_int(B.cols()), as_int(A.rows()),
              1.0, A.data(), std::max(1, as_int(A.outerStride())), B.data(),
              std::max(1, as_int(B.outerStride())), 0.0, C.data(),
              std::max(1, as_int(C.outerStride())));
}

void gemm_tn(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, RowMajorMatrixXd& C) {
  C.resize(A.cols(), B.cols());
  if (C.size() == 0) return;
  if (A.rows() == 0) {
    C.setZero();
    return;
  }
  // C's storage is the column-major Cᵀ (B.cols() × A.cols()) = Bᵀ A.
  cblas_dgemm(kColMajor, kTrans, kNoTrans, as_int(B.cols()), as_int(A.cols()), as_int(A.rows()), 1.0, B.data(),
              std::max(1, as_int(B.outerStride())), A.data(), std::max(1, as_int(A.outerStride())), 0.0, C.data(),
              std::max(1, as_int(C.outerStride())));
}

void symmetrize_from_lower(Eigen::MatrixXd& A) {
  const Eigen::Index n = A.rows();
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 1; i < n; ++i) A(j, i) = A(i, j);
}

}  // namespace posemap::gp::linalg
