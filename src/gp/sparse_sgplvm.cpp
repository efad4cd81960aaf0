#include "gp/sparse_sgplvm.h"

#include "gp/projection.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <numeric>
#include <thread>

#include "base/error.h"
#include "gp/lbfgs.h"
#include "gp/linalg.h"
#include "gp/scg.h"

// OpenBLAS's CBLAS prototypes (as in linalg.cpp): the row blocks of Y are
// strided views (leading dimension N), which linalg.h's whole-matrix
// wrappers do not take.
extern "C" {
void cblas_dsyrk(int order, int uplo, int trans, int n, int k, double alpha, const double* a,
                 int lda, double beta, double* c, int ldc);
void cblas_dgemm(int order, int transa, int transb, int m, int n, int k, double alpha,
                 const double* a, int lda, const double* b, int ldb, double beta, double* c,
                 int ldc);
}

namespace posemap::gp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kColMajor = 102, kNoTrans = 111, kTrans = 112, kLower = 122;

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

// Runs f(c) for c in [0, chunks) on `threads` workers; the first exception
// is rethrown after they stop.
template <typename F>
void for_chunks(int chunks, int threads, F f) {
  threads = std::clamp(threads, 1, std::max(1, chunks));
  if (threads == 1) {
    for (int c = 0; c < chunks; ++c) f(c);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex m;
  auto work = [&] {
    for (;;) {
      int c = next.fetch_add(1);
      if (c >= chunks) return;
      try {
        f(c);
      } catch (...) {
        std::lock_guard lock(m);
        if (!error) error = std::current_exception();
        next = chunks;
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// At most 64 chunks of at least 256 rows: a function of N only.
int chunk_rows_for(Eigen::Index N) {
  return static_cast<int>(std::max<Eigen::Index>(256, (N + 63) / 64));
}

// K_uf columns [i0, i0 + n): α e^{−γ/2 ‖x_i − z_m‖²} into out (M × n).
template <typename XMat>
void cross_kernel(const XMat& X, const Eigen::MatrixXd& Z, double alpha, double gamma, Eigen::Index i0,
                  Eigen::Index n, double* out) {
  const Eigen::Index M = Z.rows(), q = Z.cols();
  Eigen::Map<Eigen::MatrixXd> K(out, M, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    auto col = K.col(i).array();
    col = (Z.col(0).array() - X(i0 + i, 0)).square();
    for (Eigen::Index c = 1; c < q; ++c) col += (Z.col(c).array() - X(i0 + i, c)).square();
    col = alpha * (-0.5 * gamma * col).exp();
  }
}

// K_uu = α (e^{−γ/2 d²} + ε I) (full), and d² (full).
void inducing_kernel(const Eigen::MatrixXd& Z, double alpha, double gamma, double eps, Eigen::MatrixXd& K,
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
double factor_uu(const Eigen::MatrixXd& K, Eigen::MatrixXd& L) {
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

Eigen::MatrixXd lower_inverse(const Eigen::MatrixXd& L) {
  Eigen::MatrixXd I = Eigen::MatrixXd::Identity(L.rows(), L.cols());
  linalg::solve_lower(L, I, false);
  return I.triangularView<Eigen::Lower>();
}

}  // namespace

// ---------------------------------------------------------------------------
// The objective (see the header for the formulas).  Gradients, with
// C = S⁻¹Φ (M × D), Σ = S⁻¹, K_uu⁻¹ = L⁻ᵀL⁻¹:
//   ∂L/∂Ψ   = βD/2 (Σ − K_uu⁻¹) + β³/2 C Cᵀ
//   ∂L/∂Φ   = −β² C
//   ∂L/∂K_uu (Ψ, Φ fixed) = D/2 (Σ − K_uu⁻¹) + β²/2 C Cᵀ + βD/2 K_uu⁻¹ Ψ K_uu⁻¹
//   ∂L/∂K_uf = 2 (∂L/∂Ψ) K_uf − β² C W Yᵀ                 (M × N, chunk by chunk)
//   ∂L/∂β   = D/2 (tr(ΣΨ) − N/β) + ½‖Ŷ‖² − β tr(ΦᵀΣΦ) + β²/2 tr(CᵀΨC)
//             + D/2 (Nα − tr A)
//   ∂L/∂ln w_k = β‖Ŷ_k‖² − β² (ΦᵀC)_kk − N
// and through the kernels, with H = ∂L/∂K_uf ∘ K_uf and H_u = ∂L/∂K_uu ∘ K_uu:
//   ∂L/∂x_i = −γ Σ_m H_mi (x_i − z_m) + x_i
//   ∂L/∂z_m = γ Σ_i H_mi (x_i − z_m) − 2γ Σ_n (H_u)_mn (z_m − z_n)
//   ∂L/∂ln α = Σ H + Σ H_u + βDNα/2 (+1),  ∂L/∂ln γ = −γ/2 (Σ H∘d² + Σ H_u∘d²) (+1).
// ---------------------------------------------------------------------------

SparseSgplvmObjective::SparseSgplvmObjective(Eigen::MatrixXd centred, int latent_dim, int inducing,
                                             bool plain, ScaleMode scales, double jitter, int threads,
                                             WarningSink warn)
    : Y_(std::move(centred)),
      q_(latent_dim),
      M_(inducing),
      plain_(plain),
      scales_(scales),
      eps_(jitter),
      threads_(std::max(1, threads)),
      warn_(std::move(warn)) {
  if (q_ < 1) fail("the latent dimension must be at least 1 (got {})", q_);
  if (M_ < 1 || M_ > Y_.rows())
    fail("the sparse model needs 1 to {} inducing inputs (got {})", Y_.rows(), M_);
  if (!(eps_ >= 0)) fail("the inducing jitter must be ≥ 0");
  ysq_ = Y_.colwise().squaredNorm().transpose();
  last_lw_ = Eigen::VectorXd::Zero(Y_.cols());
  chunk_ = chunk_rows_for(Y_.rows());
}

int SparseSgplvmObjective::parameter_count() const {
  int n = (rows() + M_) * q_ + 3;
  if (!plain_ && scales_ == ScaleMode::Joint) n += features();
  return n;
}

double SparseSgplvmObjective::evaluate(const Eigen::VectorXd& p, Eigen::VectorXd* grad) {
  const Eigen::Index N = Y_.rows(), D = Y_.cols(), q = q_, M = M_;
  if (p.size() != parameter_count())
    fail("internal: {} parameters given, {} expected", p.size(), parameter_count());
  if (grad) grad->setZero(p.size());
  if (!p.allFinite()) return kInf;
  Eigen::Map<const Eigen::MatrixXd> X(p.data(), N, q);
  const Eigen::MatrixXd Z = Eigen::Map<const Eigen::MatrixXd>(p.data() + N * q, M, q);
  const Eigen::Index o = (N + M) * q;
  const double la = p(o), lb = p(o + 1), lg = p(o + 2);
  const double alpha = std::exp(la), beta = std::exp(lb), gamma = std::exp(lg);
  if (!(alpha > 0 && std::isfinite(alpha) && beta > 0 && std::isfinite(beta) && gamma > 0 &&
        std::isfinite(gamma)))
    return kInf;
  const bool joint = !plain_ && scales_ == ScaleMode::Joint;
  const bool profile = !plain_ && scales_ == ScaleMode::Profile;
  if (joint) {
    last_lw_ = p.segment(o + 3, D);
  } else {
    last_lw_.setZero(D);
  }
  BlasOneThread blas;
  const double dD = static_cast<double>(D), dN = static_cast<double>(N);

  // K_uu and its factor.
  Eigen::MatrixXd Kuu, D2u, L;
  inducing_kernel(Z, alpha, gamma, eps_, Kuu, D2u);
  const double extra = factor_uu(Kuu, L);
  if (extra < 0) return kInf;
  if (extra > 0) {
    if (jitter_events_ == 0)
      warn_(fmt::format("the inducing kernel matrix was not positive definite; added jitter {:.3g} "
                        "(reported once)",
                        extra));
    ++jitter_events_;
    Kuu.diagonal().array() += extra;
  }

  // Pass 1: K_uf, Ψ and Φ₀ = K_uf Y (unscaled) by chunks.
  const int chunk = chunk_;
  const int chunks = static_cast<int>((N + chunk - 1) / chunk);
  Kuf_.resize(M, N);
  part_psi_.resize(static_cast<std::size_t>(chunks));
  part_phi_.resize(static_cast<std::size_t>(chunks));
  for_chunks(chunks, threads_, [&](int c) {
    if (halted()) return;  // the whole evaluation is abandoned just below
    const Eigen::Index i0 = static_cast<Eigen::Index>(c) * chunk, n = std::min<Eigen::Index>(chunk, N - i0);
    double* k = Kuf_.data() + i0 * M;
    cross_kernel(X, Z, alpha, gamma, i0, n, k);
    Eigen::MatrixXd& psi = part_psi_[static_cast<std::size_t>(c)];
    Eigen::MatrixXd& phi = part_phi_[static_cast<std::size_t>(c)];
    psi.resize(M, M);
    phi.resize(M, D);
    cblas_dsyrk(kColMajor, kLower, kNoTrans, static_cast<int>(M), static_cast<int>(n), 1.0, k,
                static_cast<int>(M), 0.0, psi.data(), static_cast<int>(M));
    cblas_dgemm(kColMajor, kNoTrans, kNoTrans, static_cast<int>(M), static_cast<int>(D), static_cast<int>(n),
                1.0, k, static_cast<int>(M), Y_.data() + i0, static_cast<int>(N), 0.0, phi.data(),
                static_cast<int>(M));
  });
  if (halted()) return kInf;
  Eigen::MatrixXd Psi = part_psi_[0], Phi0 = part_phi_[0];
  for (int c = 1; c < chunks; ++c) {
    Psi += part_psi_[static_cast<std::size_t>(c)];
    Phi0 += part_phi_[static_cast<std::size_t>(c)];
  }
  linalg::symmetrize_from_lower(Psi);

  // The M × M algebra.
  const Eigen::MatrixXd Li = lower_inverse(L);
  Eigen::MatrixXd A = Li * Psi * Li.transpose();
  A = 0.5 * (A + A.transpose());
  Eigen::MatrixXd B = beta * A;
  B.diagonal().array() += 1.0;
  Eigen::MatrixXd LB = B;
  if (!linalg::cholesky(LB)) return kInf;
  double logdetB = 0.0;
  for (Eigen::Index m = 0; m < M; ++m) logdetB += std::log(LB(m, m));
  logdetB *= 2.0;
  Eigen::MatrixXd Bi = LB;
  linalg::inverse_from_cholesky(Bi);
  linalg::symmetrize_from_lower(Bi);
  const Eigen::MatrixXd Sigma = Li.transpose() * Bi * Li;  // S⁻¹
  const Eigen::MatrixXd C0 = Sigma * Phi0;
  const Eigen::VectorXd q0 = Phi0.cwiseProduct(C0).colwise().sum().transpose();  // (Φ₀ᵀ S⁻¹ Φ₀)_kk
  Eigen::VectorXd colsq0 = beta * ysq_ - beta * beta * q0;  // Y_kᵀ (Q + β⁻¹I)⁻¹ Y_k
  Eigen::VectorXd w2(D);
  for (Eigen::Index k = 0; k < D; ++k) {
    if (profile) {
      if (!(colsq0(k) > 0)) return kInf;
      w2(k) = dN / colsq0(k);
      last_lw_(k) = 0.5 * std::log(w2(k));
    } else {
      w2(k) = std::exp(2.0 * last_lw_(k));
    }
  }
  const Eigen::VectorXd colsq = colsq0.cwiseProduct(w2);
  const double trA = A.trace();
  const double logdet = logdetB - dN * lb;
  const double trace_term = 0.5 * beta * dD * (dN * alpha - trA);
  const double xsq = X.squaredNorm();
  last_E_ = 0.5 * dD * logdet + 0.5 * colsq.sum() + trace_term + 0.5 * xsq;
  double value = last_E_;
  if (!plain_) value += la + lb + lg - dN * last_lw_.sum();
  if (!std::isfinite(value)) return kInf;
  if (!grad) return value;

  const Eigen::MatrixXd C = C0 * w2.cwiseSqrt().asDiagonal();  // S⁻¹Φ, Φ = Φ₀W
  const Eigen::MatrixXd Kuui = Li.transpose() * Li;
  const Eigen::MatrixXd CCt = C * C.transpose();
  Eigen::MatrixXd Gpsi = 0.5 * beta * dD * (Sigma - Kuui) + 0.5 * beta * beta * beta * CCt;
  Eigen::MatrixXd Bm = B;
  Bm.diagonal().array() -= 1.0;
  const Eigen::MatrixXd Guu = 0.5 * dD * (Sigma - Kuui) + 0.5 * beta * beta * CCt +
                              0.5 * dD * (Li.transpose() * Bm * Li);
  const Eigen::MatrixXd E = C0 * w2.asDiagonal();  // C W (M × D)
  const Eigen::MatrixXd Gpsi2 = 2.0 * Gpsi;
  const Eigen::MatrixXd Eb = -beta * beta * E;

  // ∂/∂β.
  const Eigen::MatrixXd PsiC = Psi * C;
  const double trSigmaPsi = (static_cast<double>(M) - Bi.trace()) / beta;
  const double dbeta = 0.5 * dD * (trSigmaPsi - dN / beta) + 0.5 * (w2.cwiseProduct(ysq_)).sum() -
                       beta * w2.cwiseProduct(q0).sum() + 0.5 * beta * beta * C.cwiseProduct(PsiC).sum() +
                       0.5 * dD * (dN * alpha - trA);

  // Pass 2: H = ∂L/∂K_uf ∘ K_uf by chunks; the X gradient in place, the Z
  // gradient and the sums for α, γ per chunk.
  Eigen::Map<Eigen::MatrixXd> gX(grad->data(), N, q);
  part_gz_.resize(static_cast<std::size_t>(chunks));
  part_sums_.resize(static_cast<std::size_t>(chunks));
  if (halted()) return kInf;
  for_chunks(chunks, threads_, [&](int c) {
    if (halted()) return;
    const Eigen::Index i0 = static_cast<Eigen::Index>(c) * chunk, n = std::min<Eigen::Index>(chunk, N - i0);
    Eigen::Map<const Eigen::MatrixXd> K(Kuf_.data() + i0 * M, M, n);
    Eigen::MatrixXd H(M, n);
    cblas_dgemm(kColMajor, kNoTrans, kNoTrans, static_cast<int>(M), static_cast<int>(n), static_cast<int>(M),
                1.0, Gpsi2.data(), static_cast<int>(M), K.data(), static_cast<int>(M), 0.0, H.data(),
                static_cast<int>(M));
    cblas_dgemm(kColMajor, kNoTrans, kTrans, static_cast<int>(M), static_cast<int>(n), static_cast<int>(D), 1.0,
                Eb.data(), static_cast<int>(M), Y_.data() + i0, static_cast<int>(N), 1.0, H.data(),
                static_cast<int>(M));
    H.array() *= K.array();
    // With h_i = Σ_m H_mi, r_m = Σ_i H_mi and HZ = Hᵀ Z (n × q):
    //   ∂/∂x_i = x_i − γ (h_i x_i − HZ_i),  ∂/∂z_m += γ ((H X)_m − r_m z_m),
    //   Σ H∘d² = Σ_i h_i‖x_i‖² + Σ_m r_m‖z_m‖² − 2 Σ_i x_i·HZ_i.
    const Eigen::MatrixXd Xc = X.middleRows(i0, n);
    const Eigen::VectorXd hs = H.colwise().sum().transpose();
    const Eigen::VectorXd rs = H.rowwise().sum();
    const Eigen::MatrixXd HZ = H.transpose() * Z;
    gX.middleRows(i0, n) = Xc - gamma * (hs.asDiagonal() * Xc - HZ);
    Eigen::MatrixXd& gz = part_gz_[static_cast<std::size_t>(c)];
    gz = gamma * (H * Xc - rs.asDiagonal() * Z);
    const double sum_h = hs.sum();
    const double sum_hd2 = hs.dot(Xc.rowwise().squaredNorm()) + rs.dot(Z.rowwise().squaredNorm()) -
                           2.0 * Xc.cwiseProduct(HZ).sum();
    part_sums_[static_cast<std::size_t>(c)] = Eigen::Vector2d(sum_h, sum_hd2);
  });
  if (halted()) return kInf;
  Eigen::MatrixXd gZ = part_gz_[0];
  Eigen::Vector2d sums = part_sums_[0];
  for (int c = 1; c < chunks; ++c) {
    gZ += part_gz_[static_cast<std::size_t>(c)];
    sums += part_sums_[static_cast<std::size_t>(c)];
  }
  // Through K_uu: H_u = ∂L/∂K_uu ∘ K_uu (the ε and extra jitter scale with α
  // for ε only: the extra jitter is a constant).
  Eigen::MatrixXd Hu = Guu.cwiseProduct(Kuu);
  double sum_hu = Hu.sum() - extra * Guu.trace();
  double sum_hud2 = Hu.cwiseProduct(D2u).sum();
  for (Eigen::Index cc = 0; cc < q; ++cc) {
    // −2γ Σ_n (H_u)_mn (z_m − z_n).
    Eigen::VectorXd rs = Hu.rowwise().sum();
    gZ.col(cc) -= 2.0 * gamma * (rs.cwiseProduct(Z.col(cc)) - Hu * Z.col(cc));
  }
  grad->segment(N * q, M * q) = Eigen::Map<const Eigen::VectorXd>(gZ.data(), M * q);
  const double prior = plain_ ? 0.0 : 1.0;
  (*grad)(o) = sums(0) + sum_hu + 0.5 * beta * dD * dN * alpha + prior;
  (*grad)(o + 1) = beta * dbeta + prior;
  (*grad)(o + 2) = -0.5 * gamma * (sums(1) + sum_hud2) + prior;
  if (joint) grad->segment(o + 3, D) = colsq.array() - dN;
  return value;
}

// ---------------------------------------------------------------------------
// k-means for the inducing start.
// ---------------------------------------------------------------------------

Eigen::MatrixXd kmeans_rows(const Eigen::MatrixXd& X, int k, int iterations) {
  const Eigen::Index N = X.rows(), q = X.cols();
  if (k < 1 || k > N) fail("k-means: {} centres for {} points", k, N);
  Eigen::MatrixXd Zc(k, q);
  for (int m = 0; m < k; ++m)
    Zc.row(m) = X.row(static_cast<Eigen::Index>((static_cast<double>(m) + 0.5) * static_cast<double>(N) / k));
  std::vector<int> assign(static_cast<std::size_t>(N), -1);
  for (int it = 0; it < iterations; ++it) {
    bool changed = false;
    for (Eigen::Index i = 0; i < N; ++i) {
      Eigen::Index best = 0;
      (Zc.rowwise() - X.row(i)).rowwise().squaredNorm().minCoeff(&best);
      if (assign[static_cast<std::size_t>(i)] != static_cast<int>(best)) changed = true;
      assign[static_cast<std::size_t>(i)] = static_cast<int>(best);
    }
    if (!changed) break;
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(k, q);
    Eigen::VectorXd count = Eigen::VectorXd::Zero(k);
    for (Eigen::Index i = 0; i < N; ++i) {
      sum.row(assign[static_cast<std::size_t>(i)]) += X.row(i);
      count(assign[static_cast<std::size_t>(i)]) += 1;
    }
    for (int m = 0; m < k; ++m)
      if (count(m) > 0) Zc.row(m) = sum.row(m) / count(m);
  }
  return Zc;
}

// ---------------------------------------------------------------------------
// The model.
// ---------------------------------------------------------------------------

SparseSgplvm SparseSgplvm::initialise(const Eigen::MatrixXd& data, const SgplvmOptions& o,
                                      const SparseOptions& s) {
  PcaStart st = pca_start(data, o);
  const int M = std::min<int>(s.inducing, static_cast<int>(st.latent.rows()));
  if (s.inducing < 1) fail("--inducing must be at least 1 (got {})", s.inducing);
  Eigen::MatrixXd Z = kmeans_rows(st.latent, M, s.kmeans_iterations);
  return SparseSgplvm(std::move(st.mean), std::move(st.centred), std::move(st.latent), std::move(Z),
                      std::log(o.init_alpha), std::log(o.init_beta), std::log(o.init_gamma),
                      std::move(st.log_scales), o.plain, o.scales, std::move(st.active), s.jitter);
}

SparseSgplvm::SparseSgplvm(Eigen::VectorXd mean, Eigen::MatrixXd centred, Eigen::MatrixXd latent,
                           Eigen::MatrixXd inducing, double log_alpha, double log_beta, double log_gamma,
                           Eigen::VectorXd log_scales, bool plain, ScaleMode scales,
                           std::vector<int> active_columns, double jitter)
    : mean_(std::move(mean)),
      Y_(std::move(centred)),
      X_(std::move(latent)),
      Z_(std::move(inducing)),
      log_alpha_(log_alpha),
      log_beta_(log_beta),
      log_gamma_(log_gamma),
      log_w_(std::move(log_scales)),
      plain_(plain),
      scale_mode_(scales),
      active_(std::move(active_columns)),
      eps_(jitter) {
  if (active_.empty())
    for (int k = 0; k < Y_.cols(); ++k) active_.push_back(k);
  for (std::size_t i = 0; i < active_.size(); ++i)
    if (active_[i] < 0 || active_[i] >= Y_.cols() || (i > 0 && active_[i] <= active_[i - 1]))
      fail("the model's active columns must be increasing column numbers below {}", Y_.cols());
  if (Y_.rows() < 1 || Y_.cols() < 1) fail("the model has no data");
  if (mean_.size() != Y_.cols() || log_w_.size() != Y_.cols() || X_.rows() != Y_.rows() || X_.cols() < 1 ||
      Z_.cols() != X_.cols() || Z_.rows() < 1 || Z_.rows() > X_.rows())
    fail("the model's parts disagree in size (data {}×{}, mean {}, scales {}, latent {}×{}, inducing {}×{})",
         Y_.rows(), Y_.cols(), mean_.size(), log_w_.size(), X_.rows(), X_.cols(), Z_.rows(), Z_.cols());
  if (!(eps_ >= 0) || !std::isfinite(eps_)) fail("the inducing jitter must be a number ≥ 0");
  refresh();
}

Eigen::MatrixXd SparseSgplvm::active_data() const {
  if (static_cast<Eigen::Index>(active_.size()) == Y_.cols()) return Y_;
  Eigen::MatrixXd out(Y_.rows(), static_cast<Eigen::Index>(active_.size()));
  for (std::size_t a = 0; a < active_.size(); ++a) out.col(static_cast<Eigen::Index>(a)) = Y_.col(active_[a]);
  return out;
}

SparseSgplvmObjective SparseSgplvm::objective_function(int threads, WarningSink warn) const {
  return SparseSgplvmObjective(active_data(), latent_dim(), inducing(), plain_, scale_mode_, eps_, threads,
                               std::move(warn));
}

Eigen::VectorXd SparseSgplvm::parameters() const {
  const Eigen::Index N = rows(), M = inducing(), q = latent_dim(), D = modelled_features();
  const bool joint = !plain_ && scale_mode_ == ScaleMode::Joint;
  Eigen::VectorXd p((N + M) * q + 3 + (joint ? D : 0));
  p.head(N * q) = Eigen::Map<const Eigen::VectorXd>(X_.data(), N * q);
  p.segment(N * q, M * q) = Eigen::Map<const Eigen::VectorXd>(Z_.data(), M * q);
  const Eigen::Index o = (N + M) * q;
  p(o) = log_alpha_;
  p(o + 1) = log_beta_;
  p(o + 2) = log_gamma_;
  if (joint)
    for (Eigen::Index a = 0; a < D; ++a) p(o + 3 + a) = log_w_(active_[static_cast<std::size_t>(a)]);
  return p;
}

void SparseSgplvm::set_parameters(const Eigen::VectorXd& p, const Eigen::VectorXd& log_scales) {
  const Eigen::Index N = rows(), M = inducing(), q = latent_dim();
  X_ = Eigen::Map<const Eigen::MatrixXd>(p.data(), N, q);
  Z_ = Eigen::Map<const Eigen::MatrixXd>(p.data() + N * q, M, q);
  const Eigen::Index o = (N + M) * q;
  log_alpha_ = p(o);
  log_beta_ = p(o + 1);
  log_gamma_ = p(o + 2);
  for (std::size_t a = 0; a < active_.size(); ++a) log_w_(active_[a]) = log_scales(static_cast<Eigen::Index>(a));
  refresh();
}

void SparseSgplvm::refresh() {
  const Eigen::Index N = rows(), M = inducing(), D = features();
  const double alpha = this->alpha(), beta = this->beta(), gamma = this->gamma();
  BlasOneThread blas;
  Eigen::MatrixXd Kuu, D2u, L;
  inducing_kernel(Z_, alpha, gamma, eps_, Kuu, D2u);
  if (factor_uu(Kuu, L) < 0)
    fail("the model's inducing kernel matrix cannot be factored (α={:.6g}, γ={:.6g})", alpha, gamma);
  // Ψ and K_uf Y over all columns, by chunks (one thread: done once).
  const int chunk = chunk_rows_for(N);
  Eigen::MatrixXd Psi = Eigen::MatrixXd::Zero(M, M), Phi = Eigen::MatrixXd::Zero(M, D), K;
  for (Eigen::Index i0 = 0; i0 < N; i0 += chunk) {
    const Eigen::Index n = std::min<Eigen::Index>(chunk, N - i0);
    K.resize(M, n);
    cross_kernel(X_, Z_, alpha, gamma, i0, n, K.data());
    cblas_dsyrk(kColMajor, kLower, kNoTrans, static_cast<int>(M), static_cast<int>(n), 1.0, K.data(),
                static_cast<int>(M), 1.0, Psi.data(), static_cast<int>(M));
    cblas_dgemm(kColMajor, kNoTrans, kNoTrans, static_cast<int>(M), static_cast<int>(D), static_cast<int>(n),
                1.0, K.data(), static_cast<int>(M), Y_.data() + i0, static_cast<int>(N), 1.0, Phi.data(),
                static_cast<int>(M));
  }
  linalg::symmetrize_from_lower(Psi);
  const Eigen::MatrixXd Li = lower_inverse(L);
  Eigen::MatrixXd A = Li * Psi * Li.transpose();
  A = 0.5 * (A + A.transpose());
  // I − B⁻¹ = V diag(βλ/(1 + βλ)) Vᵀ with A = V Λ Vᵀ, so P = FᵀF with
  // F = diag(√(βλ/(1+βλ))) Vᵀ L⁻¹: positive semi-definite by construction.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(A);
  Eigen::VectorXd lam = eig.eigenvalues().cwiseMax(0.0);
  Eigen::VectorXd s = (beta * lam.array() / (1.0 + beta * lam.array())).sqrt();
  F_ = s.asDiagonal() * eig.eigenvectors().transpose() * Li;
  P_ = F_.transpose() * F_;
  p_norm_ = F_.squaredNorm();
  // C = β S⁻¹ Φ = β L⁻ᵀ V diag(1/(1+βλ)) Vᵀ L⁻¹ Φ.
  Eigen::VectorXd inv = (1.0 / (1.0 + beta * lam.array())).matrix();
  C_ = beta * (Li.transpose() * (eig.eigenvectors() * (inv.asDiagonal() * (eig.eigenvectors().transpose() * (Li * Phi)))));
}

double SparseSgplvm::objective(int threads) const {
  SparseSgplvmObjective f = objective_function(threads, [](const std::string&) {});
  return f.evaluate(parameters(), nullptr);
}

double SparseSgplvm::peer_objective(int threads) const {
  SparseSgplvmObjective f = objective_function(threads, [](const std::string&) {});
  f.evaluate(parameters(), nullptr);
  return f.last_peer_objective();
}

TrainReport SparseSgplvm::train(const TrainOptions& options) {
  if (options.back_constraints)
    fail("back-constraints are not available for the sparse model (their N × N kernel is what it avoids); "
         "use --model dense or leave out --back-constraints");
  auto start = std::chrono::steady_clock::now();
  int threads = options.threads > 0 ? options.threads
                                    : static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 2u));
  SparseSgplvmObjective f = objective_function(threads);
  ObjectiveFn fn = [&f](const Eigen::VectorXd& p, Eigen::VectorXd* g) { return f.evaluate(p, g); };
  TrainReport report;
  Eigen::VectorXd p0 = parameters();
  report.initial_objective = f.evaluate(p0, nullptr);
  OptimizerOptions oo = options.optimizer_options;
  if (options.checkpoint) {
    // As the dense model's (sgplvm.cpp).
    oo.callback = with_periodic(oo.callback, options.checkpoint_seconds, [&](const Eigen::VectorXd& x) {
      SparseSgplvm copy = *this;
      SparseSgplvmObjective g = copy.objective_function(threads);
      g.evaluate(x, nullptr);
      copy.set_parameters(x, g.last_log_scales());
      options.checkpoint(std::make_shared<const SparseSgplvm>(std::move(copy)));
    });
  }
  f.set_stop(oo.stop);
  OptimizerResult r = options.optimizer == OptimizerKind::Scg ? scg(fn, p0, oo) : lbfgs(fn, p0, oo);
  f.set_stop(nullptr);  // the closing evaluation below must run whole
  report.objective = f.evaluate(r.x, nullptr);
  report.peer_objective = f.last_peer_objective();
  set_parameters(r.x, f.last_log_scales());
  report.iterations = r.iterations;
  report.evaluations = r.evaluations;
  report.reason = r.reason;
  if (f.jitter_events() > 0)
    default_warning(fmt::format("jitter was needed in {} of {} evaluations", f.jitter_events(), r.evaluations));
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

// ---------------------------------------------------------------------------
// Prediction.
// ---------------------------------------------------------------------------

void SparseSgplvm::predict(const Eigen::MatrixXd& X, Eigen::MatrixXd* features, Eigen::VectorXd* variance) const {
  if (X.cols() != latent_dim())
    fail("latent points have {} coordinates; the model has {}", X.cols(), latent_dim());
  const Eigen::Index M = inducing();
  Eigen::MatrixXd Ku(M, X.rows());  // k_u(x) by columns
  cross_kernel(X, Z_, alpha(), gamma(), 0, X.rows(), Ku.data());
  if (features) {
    *features = Ku.transpose() * C_;
    features->rowwise() += mean_.transpose();
  }
  if (variance) {
    Eigen::MatrixXd FK = F_ * Ku;
    Eigen::VectorXd v = (alpha() + 1.0 / beta()) - FK.colwise().squaredNorm().transpose().array();
    *variance = v.cwiseMax(std::numeric_limits<double>::min());
  }
}

GridBasis SparseSgplvm::grid_basis() const {
  GridBasis b;
  b.points = &Z_;
  b.weights = &C_;
  b.quad = &P_;
  b.mean = &mean_;
  b.alpha = alpha();
  b.gamma = gamma();
  b.noise = 1.0 / beta();
  b.quad_norm = p_norm_;
  return b;
}

// The inverse mapping, as Sgplvm::project with the sparse predictive form:
// k = k_u(x), a = P k, σ² = k(x,x) − kᵀa, r = y_c − Cᵀk.
namespace {
struct SparseProjection {
  const SparseSgplvm& m;
  Eigen::RowVectorXd yc;
  Eigen::VectorXd w2;
  const Eigen::MatrixXd& C;
  const Eigen::MatrixXd& P;

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd* grad) const {
    return projection_phi(ProjectionBasis{m.inducing_inputs(), P, C, m.kernel(), m.modelled_features(), 0.0}, yc, w2,
                          x, grad);
  }
};
}  // namespace

double SparseSgplvm::projection_score(const Eigen::RowVectorXd& y, const Eigen::RowVectorXd& x) const {
  SparseProjection p{*this, y - mean_.transpose(), scales().array().square(), C_, P_};
  return -p(x.transpose(), nullptr);
}

Eigen::MatrixXd SparseSgplvm::project(const Eigen::MatrixXd& features, int starts) const {
  if (features.cols() != this->features())
    fail("poses have {} features; the model has {}", features.cols(), this->features());
  const Eigen::VectorXd w2 = scales().array().square();
  Eigen::MatrixXd out(features.rows(), latent_dim());
  OptimizerOptions oo;
  oo.max_iterations = 200;
  oo.x_tolerance = 1e-9;
  oo.f_tolerance = 1e-10;
  for (Eigen::Index r = 0; r < features.rows(); ++r) {
    if (!features.row(r).allFinite()) fail("pose {} has a non-finite feature", r + 1);
    SparseProjection p{*this, features.row(r) - mean_.transpose(), w2, C_, P_};
    Eigen::VectorXd dist =
        ((Y_.rowwise() - p.yc).array().square().rowwise() * w2.transpose().array()).rowwise().sum();
    std::vector<Eigen::Index> order(static_cast<std::size_t>(rows()));
    std::iota(order.begin(), order.end(), 0);
    int n_starts = std::clamp(starts, 1, rows());
    std::partial_sort(order.begin(), order.begin() + n_starts, order.end(), [&](Eigen::Index a, Eigen::Index b) {
      return dist(a) < dist(b) || (dist(a) == dist(b) && a < b);
    });
    double best = kInf;
    Eigen::VectorXd best_x = X_.row(order[0]).transpose();
    for (int s = 0; s < n_starts; ++s) {
      Eigen::VectorXd x0 = X_.row(order[static_cast<std::size_t>(s)]).transpose();
      if (!std::isfinite(p(x0, nullptr))) continue;
      OptimizerResult res = lbfgs(p, x0, oo);
      if (res.objective < best) {
        best = res.objective;
        best_x = res.x;
      }
    }
    out.row(r) = best_x.transpose();
  }
  return out;
}

// ---------------------------------------------------------------------------
// JSON: the dense model's fields plus kind, inducing and inducing_jitter.
// ---------------------------------------------------------------------------

nlohmann::json SparseSgplvm::to_json() const {
  nlohmann::json j =
      dense_fields_json(plain_, scale_mode_, mean_, Y_, X_, log_alpha_, log_beta_, log_gamma_, log_w_, active_);
  j["kind"] = "sparse";
  j["inducing"] = rows_json(Z_);
  j["inducing_jitter"] = eps_;
  return j;
}

SparseSgplvm SparseSgplvm::from_json(const nlohmann::json& j) {
  // The shared fields through the dense reader's checks.
  DenseFields d = dense_fields_from_json(j);
  auto it = j.find("inducing");
  if (it == j.end() || !it->is_array() || it->empty()) fail("gp: field 'inducing' must be an array of rows");
  const auto M = static_cast<Eigen::Index>(it->size());
  if (M > d.latent.rows()) fail("gp: field 'inducing' has {} rows, more than the {} training rows", M, d.latent.rows());
  Eigen::MatrixXd Z = matrix_from_json(j, "inducing", M, d.latent.cols());
  if (!Z.allFinite()) fail("gp: field 'inducing' holds a number that is not finite");
  auto jt = j.find("inducing_jitter");
  if (jt == j.end() || !jt->is_number()) fail("gp: field 'inducing_jitter' must be a number");
  return SparseSgplvm(std::move(d.mean), std::move(d.centred), std::move(d.latent), std::move(Z), d.log_alpha,
                      d.log_beta, d.log_gamma, std::move(d.log_scales), d.plain, d.scales, std::move(d.active),
                      jt->get<double>());
}

}  // namespace posemap::gp
