#include "gp/sgplvm.h"

#include "gp/projection.h"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "base/error.h"
#include "gp/back_constraint.h"
#include "gp/gplvm_train.h"
#include "gp/jitter.h"
#include "gp/linalg.h"

namespace posemap::gp {

using detail::factor_with_jitter;


// ---------------------------------------------------------------------------
// The model.
// ---------------------------------------------------------------------------

Sgplvm::Sgplvm(GplvmData parts) : GplvmBase(std::move(parts)) { refresh(); }

Sgplvm::Sgplvm(Eigen::VectorXd mean, Eigen::MatrixXd centred, Eigen::MatrixXd latent, double log_alpha,
               double log_beta, double log_gamma, Eigen::VectorXd log_scales, bool plain, ScaleMode scales,
               std::vector<int> active_columns)
    : Sgplvm(GplvmData{std::move(mean), std::move(centred), std::move(latent), log_alpha, log_beta, log_gamma,
                       std::move(log_scales), plain, scales, std::move(active_columns)}) {}

Sgplvm Sgplvm::initialise(const Eigen::MatrixXd& data, const SgplvmOptions& o) {
  Sgplvm m(pca_start(data, o));
  if (o.dynamics.order > 0) m.set_dynamics(o.dynamics);
  return m;
}

GplvmData pca_start(const Eigen::MatrixXd& data, const SgplvmOptions& o) {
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
  return GplvmData{std::move(mean), std::move(Y), std::move(X), std::log(o.init_alpha), std::log(o.init_beta),
                   std::log(o.init_gamma), std::move(log_w), o.plain, o.scales, std::move(active)};
}

GridBasis Sgplvm::grid_basis() const {
  GridBasis b = basis(X_, KinvY_, Kinv_, beta());  // ‖K⁻¹‖₂ ≤ β since K ⪰ β⁻¹I
  b.cholesky = &L_;
  return b;
}

SgplvmObjective Sgplvm::objective_function(WarningSink warn) const {
  SgplvmObjective f(active_data(), latent_dim(), plain_, scale_mode_, std::move(warn));
  if (dynamics_) {
    // The balanced GPDM weighs the dynamics as D/q latent dimensions'
    // worth against the D modelled features (method.md §3.1).
    DynamicsOptions o{dynamics_->order(), dynamics_->balanced(), dynamics_->clip_rows()};
    const double lambda = o.balanced ? static_cast<double>(modelled_features()) / latent_dim() : 1.0;
    f.set_dynamics(GpdmPrior(o, rows(), latent_dim(), lambda));
  }
  return f;
}

void Sgplvm::set_dynamics(const DynamicsOptions& options) {
  if (options.order == 0) {
    dynamics_.reset();
    return;
  }
  const bool same = dynamics_ && dynamics_->order() == options.order && dynamics_->balanced() == options.balanced &&
                    dynamics_->clip_rows() == options.clip_rows;
  Eigen::VectorXd lt = same ? dynamics_->log_theta() : default_dynamics_parameters();
  dynamics_ = GpdmDynamics(options.order, options.balanced, options.clip_rows, std::move(lt), X_);
}

Eigen::VectorXd Sgplvm::trailing_parameters() const {
  return dynamics_ ? dynamics_->log_theta() : Eigen::VectorXd();
}

void Sgplvm::adopt_parameters(const Eigen::VectorXd& p, Eigen::Index, Eigen::Index trailing_at) {
  if (dynamics_) {
    // Built before the old one goes: emplace would destroy what it reads.
    GpdmDynamics d(dynamics_->order(), dynamics_->balanced(), dynamics_->clip_rows(),
                   p.segment(trailing_at, kDynamicsParameters), X_);
    dynamics_ = std::move(d);
  }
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
  return detail::objective_now(*this, [this](WarningSink w) { return objective_function(std::move(w)); }, false);
}

double Sgplvm::peer_objective() const {
  return detail::objective_now(*this, [this](WarningSink w) { return objective_function(std::move(w)); }, true);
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
  std::function<Eigen::VectorXd(const Eigen::VectorXd&)> unwrap;
  if (options.back_constraints) {
    // Over the modelled columns at unit variance.
    bc.emplace(BackConstraint::unit_columns(active_data()), options.back_constraint_gamma);
    const Eigen::Index nx = rows() * latent_dim();
    Eigen::MatrixXd A = bc->weights_for(X_);
    p0.head(nx) = Eigen::Map<const Eigen::VectorXd>(A.data(), nx);
    fn = bc->wrap(fn, latent_dim());
    unwrap = [&bc, q = latent_dim()](const Eigen::VectorXd& a) { return bc->unwrap(a, q); };
  }
  detail::TrainRun run(*this, f, [](const Sgplvm& m) { return m.objective_function(); });
  return run.run(fn, p0, options, report, start, unwrap);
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

// The inverse mapping lives in gp/projection.cpp (noise floor, warm starts, threads).
double Sgplvm::projection_floor() const { return projection_noise_floor(*this); }

// ---------------------------------------------------------------------------
// JSON: the shared fields (gp/gplvm_base.h) and the dynamics.
// ---------------------------------------------------------------------------

nlohmann::json Sgplvm::to_json() const {
  nlohmann::json j = fields_json();
  if (dynamics_) j["dynamics"] = dynamics_->to_json();
  return j;
}

Sgplvm Sgplvm::from_json(const nlohmann::json& j) {
  Sgplvm m(GplvmData::from_json(j));
  if (auto it = j.find("dynamics"); it != j.end()) m.dynamics_.emplace(GpdmDynamics::from_json(*it, m.X_));
  return m;
}

}  // namespace posemap::gp
