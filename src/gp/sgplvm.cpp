#include "gp/sgplvm.h"

#include "gp/projection.h"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <optional>

#include "base/error.h"
#include "gp/back_constraint.h"
#include "gp/lbfgs.h"
#include "gp/linalg.h"
#include "gp/scg.h"

namespace posemap::gp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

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

}  // namespace

void default_warning(const std::string& message) {
  std::fprintf(stderr, "posemap: warning: %s\n", message.c_str());
}

OptimizerKind parse_optimizer_name(const std::string& name) {
  if (name == "scg") return OptimizerKind::Scg;
  if (name == "lbfgs") return OptimizerKind::Lbfgs;
  fail("unknown optimizer '{}' (expected scg or lbfgs)", name);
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
  return n;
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
  if (!std::isfinite(value)) return kInf;
  if (!grad) return value;
  if (halted()) return kInf;

  // G = ½ (D K⁻¹ − A Aᵀ) (lower triangle).
  const double half_d = 0.5 * static_cast<double>(D);
  for (Eigen::Index j = 0; j < N; ++j) G_.col(j).segment(j, N - j) *= half_d;
  linalg::syrk_lower(-0.5, A_, 1.0, G_);
  if (halted()) return kInf;

  Eigen::Map<Eigen::MatrixXd> gX(grad->data(), N, q);
  gX = X;  // the prior ½‖x‖²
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

// ---------------------------------------------------------------------------
// The model.
// ---------------------------------------------------------------------------

Sgplvm::Sgplvm(Eigen::VectorXd mean, Eigen::MatrixXd centred, Eigen::MatrixXd latent,
               double log_alpha, double log_beta, double log_gamma, Eigen::VectorXd log_scales,
               bool plain, ScaleMode scales, std::vector<int> active_columns)
    : mean_(std::move(mean)),
      Y_(std::move(centred)),
      X_(std::move(latent)),
      log_alpha_(log_alpha),
      log_beta_(log_beta),
      log_gamma_(log_gamma),
      log_w_(std::move(log_scales)),
      plain_(plain),
      scale_mode_(scales),
      active_(std::move(active_columns)) {
  if (active_.empty())
    for (int k = 0; k < Y_.cols(); ++k) active_.push_back(k);
  for (std::size_t i = 0; i < active_.size(); ++i)
    if (active_[i] < 0 || active_[i] >= Y_.cols() || (i > 0 && active_[i] <= active_[i - 1]))
      fail("the model's active columns must be increasing column numbers below {}", Y_.cols());
  if (Y_.rows() < 1 || Y_.cols() < 1) fail("the model has no data");
  if (mean_.size() != Y_.cols() || log_w_.size() != Y_.cols() || X_.rows() != Y_.rows() ||
      X_.cols() < 1)
    fail("the model's parts disagree in size (data {}×{}, mean {}, scales {}, latent {}×{})",
         Y_.rows(), Y_.cols(), mean_.size(), log_w_.size(), X_.rows(), X_.cols());
  refresh();
}

Sgplvm Sgplvm::initialise(const Eigen::MatrixXd& data, const SgplvmOptions& o) {
  PcaStart st = pca_start(data, o);
  return Sgplvm(std::move(st.mean), std::move(st.centred), std::move(st.latent), std::log(o.init_alpha),
                std::log(o.init_beta), std::log(o.init_gamma), std::move(st.log_scales), o.plain, o.scales,
                std::move(st.active));
}

PcaStart pca_start(const Eigen::MatrixXd& data, const SgplvmOptions& o) {
  const Eigen::Index N = data.rows(), D = data.cols();
  const int q = o.latent_dim;
  if (q < 1) fail("the latent dimension must be at least 1 (got {})", q);
  if (N < 2) fail("training needs at least 2 rows of data (got {})", N);
  if (D < 1) fail("the data have no columns");
  for (Eigen::Index i = 0; i < N; ++i)
    for (Eigen::Index k = 0; k < D; ++k)
      if (!std::isfinite(data(i, k))) fail("data row {} column {} is not a finite number", i + 1, k + 1);
  if (!(o.init_alpha > 0 && o.init_beta > 0 && o.init_gamma > 0))
    fail("initial α, β, γ must be positive");
  Eigen::VectorXd mean = data.colwise().mean().transpose();
  Eigen::MatrixXd Y = data.rowwise() - mean.transpose();
  Eigen::VectorXd var = Y.colwise().squaredNorm().transpose() / static_cast<double>(N);
  const double max_var = var.maxCoeff();
  if (!(max_var > 1e-24)) fail("all {} data columns are constant: nothing to model", D);
  Eigen::VectorXd log_w = Eigen::VectorXd::Zero(D);
  std::vector<int> active;
  int left_out = 0;
  for (Eigen::Index k = 0; k < D; ++k) {
    if (!o.plain && !(var(k) > 1e-10 * max_var)) {
      ++left_out;
      continue;
    }
    active.push_back(static_cast<int>(k));
    if (!o.plain) log_w(k) = -0.5 * std::log(var(k));  // unit variance per column
  }
  if (left_out > 0)
    o.warn(fmt::format("{} of {} data columns hardly vary (standard deviation below 1e-5 of the largest); "
                       "the scaled model leaves them out",
                       left_out, D));
  Eigen::MatrixXd Ys = Y * log_w.array().exp().matrix().asDiagonal();
  for (Eigen::Index k = 0, a = 0; k < D; ++k) {
    if (a < static_cast<Eigen::Index>(active.size()) && active[static_cast<std::size_t>(a)] == k) {
      ++a;
    } else {
      Ys.col(k).setZero();
    }
  }

  // Covariance PCA: X = Ys U Λ^(-1/2), so each latent column has variance 1.
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(N, q);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Ys.transpose() * Ys / static_cast<double>(N));
  const Eigen::VectorXd& lambda = eig.eigenvalues();  // ascending
  const double lmax = lambda(D - 1);
  int degenerate = 0;
  for (int c = 0; c < q; ++c) {
    Eigen::Index idx = D - 1 - c;
    if (idx < 0 || !(lambda(idx) > 1e-10 * lmax)) {
      ++degenerate;
      continue;  // a zero column: a stationary point of the objective, stays put
    }
    Eigen::VectorXd u = eig.eigenvectors().col(idx);
    Eigen::Index imax = 0;
    u.cwiseAbs().maxCoeff(&imax);
    if (u(imax) < 0) u = -u;  // fix the sign so the start does not depend on the solver
    X.col(c) = Ys * u / std::sqrt(lambda(idx));
  }
  if (degenerate > 0)
    o.warn(fmt::format("the data span fewer than {} dimensions ({} rows, {} columns); {} latent "
                       "dimension(s) start at zero and stay unused",
                       q, N, D, degenerate));
  return PcaStart{std::move(mean), std::move(Y), std::move(X), std::move(log_w), std::move(active)};
}

GridBasis Sgplvm::grid_basis() const {
  GridBasis b;
  b.points = &X_;
  b.weights = &KinvY_;
  b.quad = &Kinv_;
  b.cholesky = &L_;
  b.mean = &mean_;
  b.alpha = alpha();
  b.gamma = gamma();
  b.noise = 1.0 / beta();
  b.quad_norm = beta();  // ‖K⁻¹‖₂ ≤ β since K ⪰ β⁻¹I
  return b;
}

Eigen::MatrixXd Sgplvm::active_data() const {
  if (static_cast<Eigen::Index>(active_.size()) == Y_.cols()) return Y_;
  Eigen::MatrixXd out(Y_.rows(), static_cast<Eigen::Index>(active_.size()));
  for (std::size_t a = 0; a < active_.size(); ++a) out.col(static_cast<Eigen::Index>(a)) = Y_.col(active_[a]);
  return out;
}

SgplvmObjective Sgplvm::objective_function(WarningSink warn) const {
  return SgplvmObjective(active_data(), latent_dim(), plain_, scale_mode_, std::move(warn));
}

Eigen::VectorXd Sgplvm::parameters() const {
  const Eigen::Index N = rows(), q = latent_dim(), D = modelled_features();
  const bool joint = !plain_ && scale_mode_ == ScaleMode::Joint;
  Eigen::VectorXd p(N * q + 3 + (joint ? D : 0));
  p.head(N * q) = Eigen::Map<const Eigen::VectorXd>(X_.data(), N * q);
  p(N * q) = log_alpha_;
  p(N * q + 1) = log_beta_;
  p(N * q + 2) = log_gamma_;
  if (joint)
    for (Eigen::Index a = 0; a < D; ++a) p(N * q + 3 + a) = log_w_(active_[static_cast<std::size_t>(a)]);
  return p;
}

void Sgplvm::set_parameters(const Eigen::VectorXd& p, const Eigen::VectorXd& log_scales) {
  const Eigen::Index N = rows(), q = latent_dim();
  X_ = Eigen::Map<const Eigen::MatrixXd>(p.data(), N, q);
  log_alpha_ = p(N * q);
  log_beta_ = p(N * q + 1);
  log_gamma_ = p(N * q + 2);
  for (std::size_t a = 0; a < active_.size(); ++a) log_w_(active_[a]) = log_scales(static_cast<Eigen::Index>(a));
  refresh();
}

void Sgplvm::refresh() {
  const Eigen::Index N = rows();
  Eigen::MatrixXd Kf = rbf_cross(kernel(), X_, X_);
  const double noise = 1.0 / beta();
  auto refill = [&](Eigen::MatrixXd& L, double jitter) {
    L = Kf;
    L.diagonal().array() += noise + jitter;
  };
  Eigen::MatrixXd L;
  refill(L, 0.0);
  double jitter = factor_with_jitter(L, refill);
  if (jitter < 0) fail("the model's kernel matrix cannot be factored (α={:.6g}, β={:.6g}, γ={:.6g})",
                       alpha(), beta(), gamma());
  KinvY_ = Y_;
  linalg::solve_lower(L, KinvY_, false);
  linalg::solve_lower(L, KinvY_, true);
  Kinv_ = L;
  L_ = std::move(L);
  linalg::inverse_from_cholesky(Kinv_);
  linalg::symmetrize_from_lower(Kinv_);
  (void)N;
}

double Sgplvm::objective() const {
  SgplvmObjective f = objective_function([](const std::string&) {});
  Eigen::VectorXd p = parameters();
  return f.evaluate(p, nullptr);
}

double Sgplvm::peer_objective() const {
  SgplvmObjective f = objective_function([](const std::string&) {});
  Eigen::VectorXd p = parameters();
  f.evaluate(p, nullptr);
  return f.last_peer_objective();
}

TrainReport Sgplvm::train(const TrainOptions& options) {
  auto start = std::chrono::steady_clock::now();
  linalg::set_threads(options.threads, rows());
  SgplvmObjective f = objective_function();
  ObjectiveFn fn = [&f](const Eigen::VectorXd& p, Eigen::VectorXd* g) { return f.evaluate(p, g); };
  TrainReport report;
  Eigen::VectorXd p0 = parameters();
  report.initial_objective = f.evaluate(p0, nullptr);
  std::optional<BackConstraint> bc;
  if (options.back_constraints) {
    // Over the modelled columns at unit variance, so no channel's units
    // dominate the distances between poses.
    Eigen::MatrixXd Z = active_data();
    for (Eigen::Index k = 0; k < Z.cols(); ++k) {
      double sd = std::sqrt(Z.col(k).squaredNorm() / static_cast<double>(Z.rows()));
      if (sd > 0) Z.col(k) /= sd;
    }
    bc.emplace(Z, options.back_constraint_gamma);
    const Eigen::Index nx = rows() * latent_dim();
    Eigen::MatrixXd A = bc->weights_for(X_);
    p0.head(nx) = Eigen::Map<const Eigen::VectorXd>(A.data(), nx);
    fn = bc->wrap(fn, latent_dim());
  }
  OptimizerOptions oo = options.optimizer_options;
  if (options.checkpoint) {
    // A copy at the current point, its scales from one evaluation there
    // (profile mode) by a second objective, so f's state is left alone.
    oo.callback = with_periodic(oo.callback, options.checkpoint_seconds, [&](const Eigen::VectorXd& at) {
      Sgplvm copy = *this;
      const Eigen::VectorXd x = bc ? bc->unwrap(at, latent_dim()) : at;
      SgplvmObjective g = copy.objective_function();
      g.evaluate(x, nullptr);
      copy.set_parameters(x, g.last_log_scales());
      options.checkpoint(std::make_shared<const Sgplvm>(std::move(copy)));
    });
  }
  f.set_stop(oo.stop);
  OptimizerResult r = options.optimizer == OptimizerKind::Scg ? scg(fn, p0, oo) : lbfgs(fn, p0, oo);
  f.set_stop(nullptr);  // the closing evaluation below must run whole
  if (bc) r.x = bc->unwrap(r.x, latent_dim());
  report.objective = f.evaluate(r.x, nullptr);
  report.peer_objective = f.last_peer_objective();
  set_parameters(r.x, f.last_log_scales());
  report.iterations = r.iterations;
  report.evaluations = r.evaluations;
  report.reason = r.reason;
  if (f.jitter_events() > 0)
    default_warning(fmt::format("jitter was needed in {} of {} evaluations", f.jitter_events(),
                                r.evaluations));
  report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

// ---------------------------------------------------------------------------
// Reconstruction, eqs. (6)-(8): f(x) = μ + Yᵀ K⁻¹ k_x (the W⁻¹ (Y W)ᵀ of the
// paper cancels), σ²(x) = k(x, x) − k_xᵀ K⁻¹ k_x.
// ---------------------------------------------------------------------------

void Sgplvm::predict(const Eigen::MatrixXd& X, Eigen::MatrixXd* features,
                     Eigen::VectorXd* variance) const {
  if (X.cols() != latent_dim())
    fail("latent points have {} coordinates; the model has {}", X.cols(), latent_dim());
  const RbfKernel k = kernel();
  // Transposed kernel block (N × M) so the triangular solve works on columns.
  Eigen::MatrixXd KsT = rbf_cross(k, X_, X);
  if (features) {
    linalg::gemm_tn(KsT, KinvY_, *features);
    features->rowwise() += mean_.transpose();
  }
  if (variance) {
    // σ² = k(x,x) − ‖L⁻¹k_x‖²: half the flops of k_xᵀK⁻¹k_x and no explicit
    // inverse (better conditioned); OpenBLAS.
    linalg::solve_lower(L_, KsT, false);
    Eigen::VectorXd v = k.self() - KsT.colwise().squaredNorm().transpose().array();
    *variance = v.cwiseMax(std::numeric_limits<double>::min());
  }
}

Eigen::VectorXd Sgplvm::height(const Eigen::MatrixXd& X) const {
  Eigen::VectorXd var;
  predict(X, nullptr, &var);
  return -0.5 * static_cast<double>(modelled_features()) * var.array().log() -
         0.5 * X.rowwise().squaredNorm().array();
}

// The inverse mapping lives in gp/projection.cpp (noise floor, warm starts, threads).
double Sgplvm::projection_score(const Eigen::RowVectorXd& y, const Eigen::RowVectorXd& x) const {
  return projection_log_likelihood(*this, y, x, true);
}

Eigen::MatrixXd Sgplvm::project(const Eigen::MatrixXd& features, int starts) const {
  ProjectOptions o;
  o.starts = starts;
  return project_features(*this, features, o);
}

// ---------------------------------------------------------------------------
// JSON.
// ---------------------------------------------------------------------------

namespace {

const nlohmann::json& field(const nlohmann::json& j, const char* name) {
  if (!j.is_object()) fail("gp: expected an object");
  auto it = j.find(name);
  if (it == j.end()) fail("gp: missing field '{}'", name);
  return *it;
}

double number(const nlohmann::json& j, const char* name) {
  const auto& v = field(j, name);
  if (!v.is_number()) fail("gp: field '{}' must be a number", name);
  return v.get<double>();
}

Eigen::VectorXd vector(const nlohmann::json& j, const char* name, Eigen::Index size) {
  const auto& v = field(j, name);
  if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != size)
    fail("gp: field '{}' must be an array of {} numbers", name, size);
  Eigen::VectorXd out(size);
  for (Eigen::Index i = 0; i < size; ++i) {
    const auto& e = v[static_cast<std::size_t>(i)];
    if (!e.is_number()) fail("gp: field '{}' entry {} is not a number", name, i);
    out(i) = e.get<double>();
  }
  return out;
}

}  // namespace

Eigen::MatrixXd matrix_from_json(const nlohmann::json& j, const char* name, Eigen::Index rows,
                                 Eigen::Index cols) {
  const auto& v = field(j, name);
  if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != rows)
    fail("gp: field '{}' must be an array of {} rows", name, rows);
  Eigen::MatrixXd out(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const auto& row = v[static_cast<std::size_t>(i)];
    if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != cols)
      fail("gp: field '{}' row {} must have {} numbers", name, i, cols);
    for (Eigen::Index c = 0; c < cols; ++c) {
      const auto& e = row[static_cast<std::size_t>(c)];
      if (!e.is_number()) fail("gp: field '{}' row {} entry {} is not a number", name, i, c);
      out(i, c) = e.get<double>();
    }
  }
  return out;
}

nlohmann::json rows_json(const Eigen::MatrixXd& m) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(i, c));
    a.push_back(std::move(row));
  }
  return a;
}

namespace {

nlohmann::json vector_json(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

}  // namespace

nlohmann::json dense_fields_json(bool plain, ScaleMode scales, const Eigen::VectorXd& mean,
                                 const Eigen::MatrixXd& centred, const Eigen::MatrixXd& latent, double log_alpha,
                                 double log_beta, double log_gamma, const Eigen::VectorXd& log_scales,
                                 const std::vector<int>& active) {
  nlohmann::json j;
  j["mode"] = plain ? "plain" : "scaled";
  j["scales"] = scales == ScaleMode::Joint ? "joint" : "profile";
  j["rows"] = centred.rows();
  j["features"] = centred.cols();
  j["latent_dim"] = latent.cols();
  j["log_alpha"] = log_alpha;
  j["log_beta"] = log_beta;
  j["log_gamma"] = log_gamma;
  j["mean"] = vector_json(mean);
  j["log_scales"] = vector_json(log_scales);
  j["active_columns"] = active;
  j["latent"] = rows_json(latent);
  j["centred_data"] = rows_json(centred);
  return j;
}

nlohmann::json Sgplvm::to_json() const {
  return dense_fields_json(plain_, scale_mode_, mean_, Y_, X_, log_alpha_, log_beta_, log_gamma_, log_w_, active_);
}

Sgplvm Sgplvm::from_json(const nlohmann::json& j) {
  DenseFields d = dense_fields_from_json(j);
  return Sgplvm(std::move(d.mean), std::move(d.centred), std::move(d.latent), d.log_alpha, d.log_beta,
                d.log_gamma, std::move(d.log_scales), d.plain, d.scales, std::move(d.active));
}

DenseFields dense_fields_from_json(const nlohmann::json& j) {
  const auto& mode = field(j, "mode");
  if (!mode.is_string() || (mode != "plain" && mode != "scaled"))
    fail("gp: field 'mode' must be \"plain\" or \"scaled\"");
  const auto& sc = field(j, "scales");
  if (!sc.is_string() || (sc != "joint" && sc != "profile"))
    fail("gp: field 'scales' must be \"joint\" or \"profile\"");
  auto count = [&](const char* name, int min) {
    const auto& v = field(j, name);
    if (!v.is_number_integer() || v.get<long long>() < min || v.get<long long>() > 10'000'000)
      fail("gp: field '{}' must be an integer ≥ {}", name, min);
    return static_cast<Eigen::Index>(v.get<long long>());
  };
  Eigen::Index N = count("rows", 1), D = count("features", 1), q = count("latent_dim", 1);
  double la = number(j, "log_alpha"), lb = number(j, "log_beta"), lg = number(j, "log_gamma");
  std::vector<int> active;
  if (j.contains("active_columns")) {
    const auto& a = j["active_columns"];
    if (!a.is_array()) fail("gp: field 'active_columns' must be an array of column numbers");
    for (const auto& e : a) {
      if (!e.is_number_integer() || e.get<long long>() < 0 || e.get<long long>() >= D)
        fail("gp: field 'active_columns' must hold column numbers below {}", D);
      active.push_back(static_cast<int>(e.get<long long>()));
    }
    if (active.empty()) fail("gp: field 'active_columns' is empty");
  }
  return DenseFields{vector(j, "mean", D), matrix_from_json(j, "centred_data", N, D), matrix_from_json(j, "latent", N, q),
                     la, lb, lg, vector(j, "log_scales", D), mode == "plain",
                     sc == "joint" ? ScaleMode::Joint : ScaleMode::Profile, std::move(active)};
}

}  // namespace posemap::gp
