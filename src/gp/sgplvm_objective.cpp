// The dense Scaled GPLVM's objective (method.md §3, (M1)) and its gradient,
// with the optional GPDM dynamics term (method.md §3.1, (M8)).
#include "gp/sgplvm.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "base/error.h"
#include "gp/jitter.h"
#include "gp/linalg.h"

namespace posemap::gp {

using detail::factor_with_jitter;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

void default_warning(const std::string& message) {
  std::fprintf(stderr, "posemap: warning: %s\n", message.c_str());
}

OptimizerKind parse_optimizer_name(const std::string& name) {
  if (name == "auto") return OptimizerKind::Auto;
  if (name == "scg") return OptimizerKind::Scg;
  if (name == "lbfgs") return OptimizerKind::Lbfgs;
  fail("unknown optimizer '{}' (expected auto, scg or lbfgs)", name);
}

const char* optimizer_name(OptimizerKind kind) {
  switch (kind) {
    case OptimizerKind::Auto: return "auto";
    case OptimizerKind::Scg: return "scg";
    case OptimizerKind::Lbfgs: return "lbfgs";
  }
  return "scg";
}

// ---------------------------------------------------------------------------
// The objective and its gradient.
//
// With K = K_f + β⁻¹ I, K_f(i,j) = α exp(−γ/2 d²_ij), d²_ij = ‖x_i − x_j‖²,
// Ŷ = Y W and the Cholesky factor K = L Lᵀ:
//   ln|K| = 2 Σ ln L_ii,   Σ_k w_k² Y_kᵀK⁻¹Y_k = ‖B‖²_F with B = L⁻¹ Ŷ.
// Treating K's entries as free, dL/dK = G = ½ (D K⁻¹ − A Aᵀ) with A = K⁻¹Ŷ
// = L⁻ᵀ B (from d ln|K| = tr(K⁻¹dK), d tr(K⁻¹S) = −tr(K⁻¹SK⁻¹dK)).  Then by
// the chain rule through each parameter (M = G ∘ K_f, sums over all i, j):
//   ∂L/∂ln α = Σ M_ij                         (+1 from the prior ln α)
//   ∂L/∂ln β = −β⁻¹ tr G                      (+1 from the prior)
//   ∂L/∂ln γ = −γ/2 Σ M_ij d²_ij              (+1 from the prior)
//   ∂L/∂x_i  = −2γ Σ_j M_ij (x_i − x_j) + x_i (K_ij and K_ji both move)
//   ∂L/∂ln w_k = w_k² Y_kᵀK⁻¹Y_k − N = ‖B_k‖² − N
// (setting the last to zero gives the closed form w_k² = N / Y_kᵀK⁻¹Y_k).
// Cost: Cholesky N³/3, inverse 2N³/3, a symmetric product and a rank-D
// update 3N²D, all in OpenBLAS; the O(N²q) rest is done on one triangle.
// ---------------------------------------------------------------------------

SgplvmObjective::SgplvmObjective(Eigen::MatrixXd centred, int latent_dim, bool plain,
                                 ScaleMode scales, WarningSink warn)
    : Y_(std::move(centred)), q_(latent_dim), plain_(plain), scales_(scales), warn_(std::move(warn)) {
  if (q_ < 1) fail("the latent dimension must be at least 1 (got {})", q_);
  last_lw_ = Eigen::VectorXd::Zero(Y_.cols());
}

int SgplvmObjective::parameter_count() const {
  int n = rows() * q_ + 3;
  if (!plain_ && scales_ == ScaleMode::Joint) n += features();
  if (dyn_) n += kDynamicsParameters;
  return n;
}

// K_f and D² on the lower triangle at X, and the Cholesky factor L_ of
// K = K_f + β⁻¹I (with jitter if need be); returns ln|K|, or +inf when K
// cannot be factored or a stop was asked for.
double SgplvmObjective::factor_kernel(const Eigen::Map<const Eigen::MatrixXd>& X, double alpha, double gamma,
                                      double noise) {
  const Eigen::Index N = X.rows(), q = X.cols();
  // Squared distances and K_f on the lower triangle, one column at a time.
  D2_.resize(N, N);
  Kf_.resize(N, N);
  for (Eigen::Index j = 0; j < N; ++j) {
    auto d2 = D2_.col(j).segment(j, N - j);
    d2.setZero();
    for (Eigen::Index c = 0; c < q; ++c)
      d2.array() += (X.col(c).segment(j, N - j).array() - X(j, c)).square();
    Kf_.col(j).segment(j, N - j) = alpha * (-0.5 * gamma * d2.array()).exp();
  }
  if (halted()) return kInf;
  auto refill = [&](Eigen::MatrixXd& L, double jitter) {
    for (Eigen::Index j = 0; j < N; ++j) {
      L.col(j).segment(j, N - j) = Kf_.col(j).segment(j, N - j);
      L(j, j) += noise + jitter;
    }
  };
  L_.resize(N, N);
  refill(L_, 0.0);
  double jitter = factor_with_jitter(L_, refill);
  if (jitter < 0) return kInf;
  last_jitter_ = jitter;
  if (jitter > 0) {
    if (jitter_events_ == 0)
      warn_(fmt::format("the kernel matrix was not positive definite; added jitter {:.3g} to its "
                        "diagonal (reported once)",
                        jitter));
    ++jitter_events_;
  }
  if (halted()) return kInf;
  double logdet = 0.0;
  for (Eigen::Index i = 0; i < N; ++i) logdet += std::log(L_(i, i));
  logdet *= 2.0;
  return logdet;
}

double SgplvmObjective::evaluate(const Eigen::VectorXd& p, Eigen::VectorXd* grad) {
  const Eigen::Index N = Y_.rows(), D = Y_.cols(), q = q_;
  if (p.size() != parameter_count())
    fail("internal: {} parameters given, {} expected", p.size(), parameter_count());
  if (grad) grad->setZero(p.size());
  if (!p.allFinite()) return kInf;
  Eigen::Map<const Eigen::MatrixXd> X(p.data(), N, q);
  const double la = p(N * q), lb = p(N * q + 1), lg = p(N * q + 2);
  const double alpha = std::exp(la), beta = std::exp(lb), gamma = std::exp(lg);
  const double noise = 1.0 / beta;
  if (!(alpha > 0 && std::isfinite(alpha) && noise > 0 && std::isfinite(noise) && gamma > 0 &&
        std::isfinite(gamma)))
    return kInf;
  const bool joint = !plain_ && scales_ == ScaleMode::Joint;
  const bool profile = !plain_ && scales_ == ScaleMode::Profile;
  if (joint) {
    last_lw_ = p.segment(N * q + 3, D);
  } else {
    last_lw_.setZero(D);
  }

  const double logdet = factor_kernel(X, alpha, gamma, noise);
  if (!std::isfinite(logdet)) return kInf;

  // Ŷ = Y W.  With a gradient wanted, K⁻¹ is needed anyway, and A = K⁻¹Ŷ by
  // one symmetric product is cheaper than two triangular solves; for the
  // value alone, B = L⁻¹Ŷ and ‖B‖² suffice.
  B_ = Y_;
  if (joint) B_ *= last_lw_.array().exp().matrix().asDiagonal();
  Eigen::VectorXd colsq(D);  // w_k² Y_kᵀK⁻¹Y_k
  if (grad) {
    G_ = L_;
    linalg::inverse_from_cholesky(G_);
    if (halted()) return kInf;
    linalg::symm_lower(G_, B_, A_);
    colsq = B_.cwiseProduct(A_).colwise().sum().transpose();
  } else {
    linalg::solve_lower(L_, B_, false);
    colsq = B_.colwise().squaredNorm().transpose();
  }
  if (profile) {
    // w_k² = N / Y_kᵀK⁻¹Y_k; a column with Y_kᵀK⁻¹Y_k = 0 is constant and was
    // rejected at initialisation.
    for (Eigen::Index k = 0; k < D; ++k) {
      double w2 = static_cast<double>(N) / colsq(k);
      last_lw_(k) = 0.5 * std::log(w2);
      if (grad) A_.col(k) *= std::sqrt(w2);
      colsq(k) *= w2;
    }
  }
  const double data = colsq.sum();
  const double xsq = X.squaredNorm();
  last_E_ = 0.5 * static_cast<double>(D) * logdet + 0.5 * data + 0.5 * xsq;
  double value = last_E_;
  if (!plain_) value += la + lb + lg - static_cast<double>(N) * last_lw_.sum();
  // GPDM (method.md §3.1): L_dyn of (M8) instead of the prior ½ Σ‖x_i‖².
  Eigen::MatrixXd g_dyn;
  Eigen::VectorXd g_theta;
  if (dyn_) {
    const Eigen::Index at = p.size() - kDynamicsParameters;
    if (grad) g_dyn.setZero(N, q);
    const double l_dyn = dyn_->evaluate(X, p.segment(at, kDynamicsParameters), grad ? &g_dyn : nullptr,
                                        grad ? &g_theta : nullptr);
    // K_d not factorable or θ overflowing: no gradient was written (the
    // balanced λ = D/q drives θ there on some starts).
    if (!std::isfinite(l_dyn)) return kInf;
    value += l_dyn - 0.5 * xsq;
    if (grad) grad->segment(at, kDynamicsParameters) = g_theta;
  }
  if (!std::isfinite(value)) return kInf;
  if (!grad) return value;
  if (halted()) return kInf;

  // G = ½ (D K⁻¹ − A Aᵀ) (lower triangle).
  const double half_d = 0.5 * static_cast<double>(D);
  for (Eigen::Index j = 0; j < N; ++j) G_.col(j).segment(j, N - j) *= half_d;
  linalg::syrk_lower(-0.5, A_, 1.0, G_);
  if (halted()) return kInf;

  Eigen::Map<Eigen::MatrixXd> gX(grad->data(), N, q);
  if (dyn_) {
    gX = g_dyn;  // ∂L_dyn/∂X (M9)
  } else {
    gX = X;  // the prior ½‖x‖²
  }
  double sum_m = 0.0, sum_md2 = 0.0, trace_g = 0.0;
  Eigen::VectorXd m(N), t(N);
  for (Eigen::Index j = 0; j < N; ++j) {
    if ((j & 255) == 255 && halted()) return kInf;
    trace_g += G_(j, j);
    sum_m += G_(j, j) * Kf_(j, j);
    const Eigen::Index len = N - j - 1;
    if (len == 0) continue;
    auto mj = m.head(len);
    mj = G_.col(j).tail(len).cwiseProduct(Kf_.col(j).tail(len));
    sum_m += 2.0 * mj.sum();
    sum_md2 += 2.0 * mj.dot(D2_.col(j).tail(len));
    for (Eigen::Index c = 0; c < q; ++c) {
      // Pairs (i > j): −2γ M_ij (x_i − x_j) on x_i, the opposite on x_j.
      auto tj = t.head(len).array();
      tj = mj.array() * (X.col(c).tail(len).array() - X(j, c));
      gX.col(c).tail(len).array() -= 2.0 * gamma * tj;
      gX(j, c) += 2.0 * gamma * tj.sum();
    }
  }
  const double prior = plain_ ? 0.0 : 1.0;
  (*grad)(N * q) = sum_m + prior;
  (*grad)(N * q + 1) = -noise * trace_g + prior;
  (*grad)(N * q + 2) = -0.5 * gamma * sum_md2 + prior;
  if (joint) grad->segment(N * q + 3, D) = colsq.array() - static_cast<double>(N);
  return value;
}

}  // namespace posemap::gp
