// Dense kernels on OpenBLAS for the GP layer (the O(N³) part of the objective).
// Eigen alone without -march runs these at a fraction of the machine's speed;
// OpenBLAS dispatches on the CPU at run time, so the binary stays portable.
// Matrices are Eigen column-major; only the lower triangle of symmetric
// matrices is read or written unless stated.
#pragma once

#include <Eigen/Core>

#include <string>

namespace posemap::gp::linalg {

// OpenBLAS threads for all following calls (global).  0: pick from the size
// of the problem (one thread below N = 400, where thread start-up costs more
// than it saves; two above).
void set_threads(int threads, int problem_size = 0);
int threads();
// The kernel family OpenBLAS chose for this CPU ("Haswell", "SkylakeX", ...;
// OPENBLAS_CORETYPE decides when set), for benchmarks to print beside their
// figures.
std::string blas_core();

// In place: the lower Cholesky factor of the symmetric positive definite A
// (lower triangle read).  Returns false when A is not positive definite.
bool cholesky(Eigen::MatrixXd& A);
// In place: A holding a lower Cholesky factor L becomes (LLᵀ)⁻¹, lower triangle.
void inverse_from_cholesky(Eigen::MatrixXd& A);
// B ← L⁻¹ B (transpose = false) or L⁻ᵀ B (transpose = true), L lower.
void solve_lower(const Eigen::MatrixXd& L, Eigen::MatrixXd& B, bool transpose);
// C ← S B with S symmetric (lower triangle read).
void symm_lower(const Eigen::MatrixXd& S, const Eigen::MatrixXd& B, Eigen::MatrixXd& C);
// C ← alpha·A Aᵀ + beta·C, lower triangle of C.
void syrk_lower(double alpha, const Eigen::MatrixXd& A, double beta, Eigen::MatrixXd& C);
// C ← A B (plain GEMM, for the benchmark's reference figure).
void gemm(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& C);
// B ← Lᵀ B, L lower triangular.
void trmm_lower_transposed(const Eigen::MatrixXd& L, Eigen::MatrixXd& B);
// C ← Aᵀ B.
void gemm_tn(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& C);
// The same into a row-major C (computed as Cᵀ = Bᵀ A), for callers that read
// C a row at a time.
using RowMajorMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
void gemm_tn(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, RowMajorMatrixXd& C);
// Mirrors the lower triangle into the upper one.
void symmetrize_from_lower(Eigen::MatrixXd& A);

}  // namespace posemap::gp::linalg
