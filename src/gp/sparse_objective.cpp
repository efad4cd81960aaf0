// The sparse model's objective and gradient (gp/sparse_sgplvm.h gives the
// bound): two chunked passes over the rows and the M × M algebra between.
#include "gp/sparse_sgplvm.h"

#include <fmt/format.h>

#include <cmath>

#include "base/error.h"
#include "gp/sparse_kernels.h"

namespace posemap::gp {

using namespace sparse_detail;

namespace {
constexpr int kStatisticGroups = 16;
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
    : q_(latent_dim),
      M_(inducing),
      plain_(plain),
      scales_(scales),
      eps_(jitter),
      threads_(std::max(1, threads)),
      warn_(std::move(warn)) {
  if (q_ < 1) fail("the latent dimension must be at least 1 (got {})", q_);
  if (M_ < 1 || M_ > centred.rows())
    fail("the sparse model needs 1 to {} inducing inputs (got {})", centred.rows(), M_);
  if (!(eps_ >= 0)) fail("the inducing jitter must be ≥ 0");
  ysq_ = centred.colwise().squaredNorm().transpose();
  last_lw_ = Eigen::VectorXd::Zero(centred.cols());
  chunk_ = chunk_rows_for(centred.rows());
  // Y is kept only as Yᵀ below K_uf.
  KY_.resize(M_ + centred.cols(), centred.rows());
  KY_.bottomRows(centred.cols()) = centred.transpose();
}

int SparseSgplvmObjective::parameter_count() const {
  int n = (rows() + M_) * q_ + 3;
  if (!plain_ && scales_ == ScaleMode::Joint) n += features();
  return n;
}

// Pass 1: K_uf (kept in KY_ for pass 2), Ψ = K_uf K_ufᵀ and Φ₀ = K_uf Y
// (unscaled), by chunks of rows.  False when stopped.
bool SparseSgplvmObjective::statistics(const Eigen::Ref<const Eigen::MatrixXd>& X, const Eigen::MatrixXd& Z,
                                       double alpha, double gamma, Eigen::MatrixXd& Psi, Eigen::MatrixXd& Phi0) {
  const Eigen::Index N = rows(), D = features(), M = M_, P = M + D;
  const int chunk = chunk_;
  const int chunks = static_cast<int>((N + chunk - 1) / chunk);
  // Consecutive chunks form at most kStatisticGroups groups, each summed in
  // place in chunk order, so the partial sums (and their reduction below) stay
  // few while the result does not depend on the thread count.
  const int per_group = (chunks + kStatisticGroups - 1) / kStatisticGroups;
  const int groups = (chunks + per_group - 1) / per_group;
  part_psi_.resize(static_cast<std::size_t>(groups));
  part_phi_.resize(static_cast<std::size_t>(groups));
  parallel_for(groups, threads_, [&](int g) {
    Eigen::MatrixXd& psi = part_psi_[static_cast<std::size_t>(g)];
    Eigen::MatrixXd& phi = part_phi_[static_cast<std::size_t>(g)];
    psi.resize(M, M);
    phi.resize(M, D);
    for (int c = g * per_group; c < std::min(chunks, (g + 1) * per_group); ++c) {
      if (halted()) return;  // the whole evaluation is abandoned just below
      const Eigen::Index i0 = static_cast<Eigen::Index>(c) * chunk, n = std::min<Eigen::Index>(chunk, N - i0);
      double* k = KY_.data() + i0 * P;
      const double sum = c == g * per_group ? 0.0 : 1.0;
      cross_kernel(X, Z, alpha, gamma, i0, n, k, P);
      cblas_dsyrk(kColMajor, kLower, kNoTrans, static_cast<int>(M), static_cast<int>(n), 1.0, k,
                  static_cast<int>(P), sum, psi.data(), static_cast<int>(M));
      cblas_dgemm(kColMajor, kNoTrans, kTrans, static_cast<int>(M), static_cast<int>(D), static_cast<int>(n), 1.0,
                  k, static_cast<int>(P), k + M, static_cast<int>(P), sum, phi.data(), static_cast<int>(M));
    }
  });
  if (halted()) return false;
  Psi = part_psi_[0];
  Phi0 = part_phi_[0];
  for (int g = 1; g < groups; ++g) {
    Psi += part_psi_[static_cast<std::size_t>(g)];
    Phi0 += part_phi_[static_cast<std::size_t>(g)];
  }
  linalg::symmetrize_from_lower(Psi);
  return true;
}

// Pass 2: H = ∂L/∂K_uf ∘ K_uf by chunks, with ∂L/∂K_uf = [Gpsi2 | Eb] [K_uf; Yᵀ];
// the X gradient into gX, the Z gradient through K_uf into gZ, and
// sums = (Σ H, Σ H∘d²) for α and γ.  False when stopped.
bool SparseSgplvmObjective::cross_gradient(const Eigen::Ref<const Eigen::MatrixXd>& X, const Eigen::MatrixXd& Z,
                                           double gamma, const Eigen::MatrixXd& GE, Eigen::Ref<Eigen::MatrixXd> gX,
                                           Eigen::MatrixXd& gZ, Eigen::Vector2d& sums) {
  const Eigen::Index N = rows(), M = M_, P = KY_.rows(), q = q_;
  const int chunk = chunk_;
  const int chunks = static_cast<int>((N + chunk - 1) / chunk);
  part_gz_.resize(static_cast<std::size_t>(chunks));
  part_sums_.resize(static_cast<std::size_t>(chunks));
  const Eigen::VectorXd zsq = Z.rowwise().squaredNorm();
  parallel_for(chunks, threads_, [&](int c) {
    if (halted()) return;
    const Eigen::Index i0 = static_cast<Eigen::Index>(c) * chunk, n = std::min<Eigen::Index>(chunk, N - i0);
    const double* ky = KY_.data() + i0 * P;
    Eigen::MatrixXd H(M, n);
    cblas_dgemm(kColMajor, kNoTrans, kNoTrans, static_cast<int>(M), static_cast<int>(n), static_cast<int>(P), 1.0,
                GE.data(), static_cast<int>(M), ky, static_cast<int>(P), 0.0, H.data(), static_cast<int>(M));
    // Column by column, with H_mi ← H_mi K_mi, h_i = Σ_m H_mi, r_m = Σ_i H_mi
    // and (HZ)_i = Σ_m H_mi z_m:
    //   ∂/∂x_i = x_i − γ (h_i x_i − HZ_i),  ∂/∂z_m += γ ((H X)_m − r_m z_m),
    //   Σ H∘d² = Σ_i h_i‖x_i‖² + Σ_m r_m‖z_m‖² − 2 Σ_i x_i·HZ_i.
    Eigen::VectorXd rs = Eigen::VectorXd::Zero(M), x(q), hz(q);
    Eigen::MatrixXd HX = Eigen::MatrixXd::Zero(M, q);
    double sum_h = 0.0, sum_hd2 = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index cc = 0; cc < q; ++cc) x(cc) = X(i0 + i, cc);
      const double hi = weight_column(H.col(i).data(), ky + i * P, Z.data(), M, static_cast<int>(q), x.data(), M,
                                      rs.data(), HX.data(), M, hz.data());
      double xsq = 0.0, xhz = 0.0;
      for (Eigen::Index cc = 0; cc < q; ++cc) {
        gX(i0 + i, cc) = x(cc) - gamma * (hi * x(cc) - hz(cc));
        xsq += x(cc) * x(cc);
        xhz += x(cc) * hz(cc);
      }
      sum_h += hi;
      sum_hd2 += hi * xsq - 2.0 * xhz;
    }
    sum_hd2 += rs.dot(zsq);
    part_gz_[static_cast<std::size_t>(c)] = gamma * (HX - rs.asDiagonal() * Z);
    part_sums_[static_cast<std::size_t>(c)] = Eigen::Vector2d(sum_h, sum_hd2);
  });
  if (halted()) return false;
  gZ = part_gz_[0];
  sums = part_sums_[0];
  for (int c = 1; c < chunks; ++c) {
    gZ += part_gz_[static_cast<std::size_t>(c)];
    sums += part_sums_[static_cast<std::size_t>(c)];
  }
  return true;
}

// K_uu (with any extra jitter on its diagonal), the inducing inputs' d² and
// K_uu's lower factor; returns the extra jitter, −1 when it cannot be factored.
double SparseSgplvmObjective::inducing_factor(const Eigen::MatrixXd& Z, double alpha, double gamma,
                                              Eigen::MatrixXd& Kuu, Eigen::MatrixXd& D2u, Eigen::MatrixXd& L) {
  inducing_kernel(Z, alpha, gamma, eps_, Kuu, D2u);
  const double extra = factor_uu(Kuu, L);
  if (extra > 0) {
    if (jitter_events_ == 0)
      warn_(fmt::format("the inducing kernel matrix was not positive definite; added jitter {:.3g} "
                        "(reported once)",
                        extra));
    ++jitter_events_;
    Kuu.diagonal().array() += extra;
  }
  return extra;
}

double SparseSgplvmObjective::evaluate(const Eigen::VectorXd& p, Eigen::VectorXd* grad) {
  const Eigen::Index N = rows(), D = features(), q = q_, M = M_;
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

  Eigen::MatrixXd Kuu, D2u, L;
  const double extra = inducing_factor(Z, alpha, gamma, Kuu, D2u, L);
  if (extra < 0) return kInf;

  Eigen::MatrixXd Psi, Phi0;
  if (!statistics(X, Z, alpha, gamma, Psi, Phi0)) return kInf;

  // The M × M algebra.
  // Products with L⁻¹ are triangular solves (docs/method.md §3.2): A = L⁻¹ΨL⁻ᵀ.
  const Eigen::MatrixXd A = congruence(L, Psi, false);
  Eigen::MatrixXd B = beta * A;
  B.diagonal().array() += 1.0;
  Eigen::MatrixXd LB = B;
  if (!linalg::cholesky(LB)) return kInf;
  double logdetB = 0.0;
  for (Eigen::Index m = 0; m < M; ++m) logdetB += std::log(LB(m, m));
  logdetB *= 2.0;
  Eigen::MatrixXd C0 = Phi0;
  linalg::solve_lower(L, C0, false);
  linalg::solve_lower(LB, C0, false);
  const Eigen::VectorXd q0 = C0.colwise().squaredNorm().transpose();  // (Φ₀ᵀ S⁻¹ Φ₀)_kk
  linalg::solve_lower(LB, C0, true);
  linalg::solve_lower(L, C0, true);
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

  // With S = L B Lᵀ: Σ − K_uu⁻¹ = L⁻ᵀ(B⁻¹ − I)L⁻¹, and K_uu⁻¹ΨK_uu⁻¹ scaled by β
  // is L⁻ᵀ(B − I)L⁻¹, so the two M × M gradients need two congruences.
  Eigen::MatrixXd Bi = LB;
  linalg::inverse_from_cholesky(Bi);
  linalg::symmetrize_from_lower(Bi);
  const double trBi = Bi.trace();
  Bi.diagonal().array() -= 1.0;  // B⁻¹ − I from here on
  const Eigen::MatrixXd SigmaMinusKuui = congruence(L, Bi, true);
  Bi += beta * A;  // B⁻¹ − I + (B − I)
  const Eigen::MatrixXd C = C0 * w2.cwiseSqrt().asDiagonal();  // S⁻¹Φ, Φ = Φ₀W
  const Eigen::MatrixXd CCt = product(C, false, C, true);
  const Eigen::MatrixXd Gpsi = 0.5 * beta * dD * SigmaMinusKuui + 0.5 * beta * beta * beta * CCt;
  const Eigen::MatrixXd Guu = 0.5 * dD * congruence(L, Bi, true) + 0.5 * beta * beta * CCt;
  const Eigen::MatrixXd E = C0 * w2.asDiagonal();  // C W (M × D)

  // ∂/∂β.
  const Eigen::MatrixXd PsiC = product(Psi, false, C, false);
  const double trSigmaPsi = (static_cast<double>(M) - trBi) / beta;
  const double dbeta = 0.5 * dD * (trSigmaPsi - dN / beta) + 0.5 * (w2.cwiseProduct(ysq_)).sum() -
                       beta * w2.cwiseProduct(q0).sum() + 0.5 * beta * beta * C.cwiseProduct(PsiC).sum() +
                       0.5 * dD * (dN * alpha - trA);

  Eigen::Map<Eigen::MatrixXd> gX(grad->data(), N, q);
  Eigen::MatrixXd gZ;
  Eigen::Vector2d sums;
  Eigen::MatrixXd GE(M, M + D);
  GE << 2.0 * Gpsi, -beta * beta * E;
  if (halted() || !cross_gradient(X, Z, gamma, GE, gX, gZ, sums)) return kInf;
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

}  // namespace posemap::gp
