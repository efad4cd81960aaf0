#include "gp/sparse_sgplvm.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>
#include <tuple>

#include "base/error.h"
#include "base/npz.h"
#include "gp/gplvm_train.h"
#include "gp/back_constraint.h"
#include "gp/linalg.h"
#include "gp/sparse_kernels.h"

namespace posemap::gp {

using namespace sparse_detail;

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
  GplvmData st = pca_start(data, o);
  const int M = std::min<int>(s.inducing, static_cast<int>(st.latent.rows()));
  if (s.inducing < 1) fail("--inducing must be at least 1 (got {})", s.inducing);
  Eigen::MatrixXd Z = kmeans_rows(st.latent, M, s.kmeans_iterations);
  return SparseSgplvm(std::move(st), std::move(Z), s.jitter);
}

SparseSgplvm::SparseSgplvm(GplvmData parts, Eigen::MatrixXd inducing, double jitter)
    : GplvmBase(std::move(parts)), Z_(std::move(inducing)), eps_(jitter) {
  check_parts();
  refresh();
}

SparseSgplvm::SparseSgplvm(GplvmData parts, Eigen::MatrixXd inducing, double jitter, Caches caches)
    : GplvmBase(std::move(parts)), Z_(std::move(inducing)), eps_(jitter) {
  check_parts();
  const Eigen::Index M = Z_.rows();
  if (caches.weights.rows() != M || caches.weights.cols() != features() || caches.variance_factor.rows() != M ||
      caches.variance_factor.cols() != M)
    fail("the model's prediction caches are {}×{} and {}×{}; its {} inducing inputs and {} features need {}×{} and {}×{}",
         caches.weights.rows(), caches.weights.cols(), caches.variance_factor.rows(), caches.variance_factor.cols(),
         M, features(), M, features(), M, M);
  C_ = std::move(caches.weights);
  F_ = std::move(caches.variance_factor);
  derive_from_factor();
}

void SparseSgplvm::check_parts() const {
  if (Z_.cols() != X_.cols() || Z_.rows() < 1 || Z_.rows() > X_.rows())
    fail("the model's parts disagree in size (data {}×{}, mean {}, scales {}, latent {}×{}, inducing {}×{})",
         Y_.rows(), Y_.cols(), mean_.size(), log_w_.size(), X_.rows(), X_.cols(), Z_.rows(), Z_.cols());
  if (!(eps_ >= 0) || !std::isfinite(eps_)) fail("the inducing jitter must be a number ≥ 0");
}

SparseSgplvm::SparseSgplvm(Eigen::VectorXd mean, Eigen::MatrixXd centred, Eigen::MatrixXd latent,
                           Eigen::MatrixXd inducing, double log_alpha, double log_beta, double log_gamma,
                           Eigen::VectorXd log_scales, bool plain, ScaleMode scales,
                           std::vector<int> active_columns, double jitter)
    : SparseSgplvm(GplvmData{std::move(mean), std::move(centred), std::move(latent), log_alpha, log_beta, log_gamma,
                             std::move(log_scales), plain, scales, std::move(active_columns)},
                   std::move(inducing), jitter) {}

SparseSgplvmObjective SparseSgplvm::objective_function(int threads, WarningSink warn) const {
  return SparseSgplvmObjective(active_data(), latent_dim(), inducing(), plain_, scale_mode_, eps_, threads,
                               std::move(warn));
}

void SparseSgplvm::adopt_parameters(const Eigen::VectorXd& p, Eigen::Index inducing_at, Eigen::Index) {
  Z_ = Eigen::Map<const Eigen::MatrixXd>(p.data() + inducing_at, Z_.rows(), Z_.cols());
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
  derive_from_factor();
  // C = β S⁻¹ Φ = β L⁻ᵀ V diag(1/(1+βλ)) Vᵀ L⁻¹ Φ.
  Eigen::VectorXd inv = (1.0 / (1.0 + beta * lam.array())).matrix();
  C_ = beta * (Li.transpose() * (eig.eigenvectors() * (inv.asDiagonal() * (eig.eigenvectors().transpose() * (Li * Phi)))));
}

void SparseSgplvm::derive_from_factor() {
  BlasOneThread blas;
  P_ = F_.transpose() * F_;
  // F = QU (U upper) gives P = UᵀU: R = Uᵀ.
  R_ = Eigen::HouseholderQR<Eigen::MatrixXd>(F_).matrixQR().triangularView<Eigen::Upper>().toDenseMatrix().transpose();
  p_norm_ = F_.squaredNorm();
}

double SparseSgplvm::objective(int threads) const {
  return detail::objective_now(*this, [&](WarningSink w) { return objective_function(threads, std::move(w)); }, false);
}

double SparseSgplvm::peer_objective(int threads) const {
  return detail::objective_now(*this, [&](WarningSink w) { return objective_function(threads, std::move(w)); }, true);
}

TrainReport SparseSgplvm::train(const TrainOptions& options) {
  auto start = std::chrono::steady_clock::now();
  int threads = options.threads > 0 ? options.threads
                                    : static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 2u));
  SparseSgplvmObjective f = objective_function(threads);
  ObjectiveFn fn = [&f](const Eigen::VectorXd& p, Eigen::VectorXd* g) { return f.evaluate(p, g); };
  TrainReport report;
  Eigen::VectorXd p0 = parameters();
  report.initial_objective = f.evaluate(p0, nullptr);
  std::optional<BackConstraint> bc;
  std::function<Eigen::VectorXd(const Eigen::VectorXd&)> unwrap;
  if (options.back_constraints) {
    // As many centres as inducing inputs (gp/back_constraint.h): N × M, like
    // K_uf.  A starts at the ridge fit of the PCA start.
    bc.emplace(BackConstraint::with_centres(BackConstraint::unit_columns(active_data()), inducing(),
                                            options.back_constraint_gamma));
    const Eigen::Index nx = rows() * latent_dim();
    const Eigen::MatrixXd A = bc->weights_for(X_);
    Eigen::VectorXd z(A.size() + p0.size() - nx);
    z.head(A.size()) = Eigen::Map<const Eigen::VectorXd>(A.data(), A.size());
    z.tail(p0.size() - nx) = p0.tail(p0.size() - nx);
    p0 = std::move(z);
    fn = bc->wrap(fn, latent_dim());
    unwrap = [&bc, q = latent_dim()](const Eigen::VectorXd& a) { return bc->unwrap(a, q); };
  }
  detail::TrainRun run(*this, f, [threads](const SparseSgplvm& m) { return m.objective_function(threads); });
  return run.run(fn, p0, options, report, start, unwrap);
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
  GridBasis b = basis(Z_, C_, P_, p_norm_);
  b.quad_factor = &R_;
  return b;
}

// The inverse mapping lives in gp/projection.cpp.

// ---------------------------------------------------------------------------
// JSON: the shared fields plus kind, inducing and inducing_jitter.
// ---------------------------------------------------------------------------

nlohmann::json SparseSgplvm::to_json() const {
  nlohmann::json j = fields_json();
  j["kind"] = "sparse";
  j["inducing"] = rows_json(Z_);
  j["inducing_jitter"] = eps_;
  // A binary model also stores the prediction's caches, so that loading it
  // costs its arrays' copy, not a pass over the rows (docs/model-format.md).
  if (npz::current_writer())
    j["predictive"] = {{"weights", rows_json(C_)}, {"variance_factor", rows_json(F_)}};
  return j;
}

SparseSgplvm SparseSgplvm::from_json(const nlohmann::json& j) {
  // The shared fields through the shared reader's checks.
  GplvmData d = GplvmData::from_json(j);
  auto it = j.find("inducing");
  // Rows as text, or an array of a binary model's archive (base/npz.h).
  const long long rows = it == j.end() ? 0 : it->is_array() ? static_cast<long long>(it->size())
                                                            : npz::Archive::reference_rows(*it);
  if (rows < 1) fail("gp: field 'inducing' must be an array of rows");
  const auto M = static_cast<Eigen::Index>(rows);
  if (M > d.latent.rows()) fail("gp: field 'inducing' has {} rows, more than the {} training rows", M, d.latent.rows());
  Eigen::MatrixXd Z = matrix_from_json(j, "inducing", M, d.latent.cols());
  if (!Z.allFinite()) fail("gp: field 'inducing' holds a number that is not finite");
  if (Z.cwiseAbs().maxCoeff() > 1e6) fail("gp: field 'inducing' holds a number beyond the ±1e+06 a model can hold");
  auto jt = j.find("inducing_jitter");
  if (jt == j.end() || !jt->is_number()) fail("gp: field 'inducing_jitter' must be a number");
  const double jitter = jt->get<double>();
  if (!std::isfinite(jitter) || jitter < 0 || jitter > 1)
    fail("gp: field 'inducing_jitter' is {}; expected a number from 0 to 1", jitter);
  auto pt = j.find("predictive");
  if (pt == j.end()) return SparseSgplvm(std::move(d), std::move(Z), jitter);
  if (!pt->is_object()) fail("gp: field 'predictive' must be an object of 'weights' and 'variance_factor'");
  // Read whole, not trusted for size: each is checked against M and D.
  Caches c;
  for (auto [name, out, cols] : {std::tuple{"weights", &c.weights, d.centred.cols()},
                                 std::tuple{"variance_factor", &c.variance_factor, M}}) {
    const std::string field = std::string("predictive.") + name;
    if (!pt->contains(name)) fail("gp: missing field '{}'", field);
    try {
      *out = matrix_from_json(*pt, name, M, cols);
    } catch (const Error& e) {
      fail("gp: field 'predictive': {}", e.what());
    }
    if (!out->allFinite()) fail("gp: field '{}' holds a number that is not finite", field);
  }
  return SparseSgplvm(std::move(d), std::move(Z), jitter, std::move(c));
}

}  // namespace posemap::gp
