#include "gp/gpdm.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "base/error.h"
#include "gp/kernel.h"
#include "gp/linalg.h"

namespace posemap::gp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Z (M × order·q): the transitions' inputs [x_{t-1}, x_{t-2}] side by side.
Eigen::MatrixXd gather_inputs(const Transitions& t, const Eigen::MatrixXd& X, int order) {
  const Eigen::Index M = static_cast<Eigen::Index>(t.output.size()), q = X.cols();
  Eigen::MatrixXd Z(M, order * q);
  for (Eigen::Index m = 0; m < M; ++m)
    for (int o = 0; o < order; ++o) Z.block(m, o * q, 1, q) = X.row(t.in[static_cast<std::size_t>(m)][static_cast<std::size_t>(o)]);
  return Z;
}

Eigen::MatrixXd gather_outputs(const Transitions& t, const Eigen::MatrixXd& X) {
  Eigen::MatrixXd Xo(static_cast<Eigen::Index>(t.output.size()), X.cols());
  for (std::size_t m = 0; m < t.output.size(); ++m) Xo.row(static_cast<Eigen::Index>(m)) = X.row(t.output[m]);
  return Xo;
}

// The kernel (M7) between two sets of inputs, without the noise.
Eigen::MatrixXd dynamics_cross(const Eigen::VectorXd& theta, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  Eigen::MatrixXd K = (theta(0) * (-0.5 * theta(1) * squared_distances(A, B).array()).exp()).matrix();
  K.noalias() += theta(2) * A * B.transpose();
  return K;
}

bool finite_theta(const Eigen::VectorXd& theta) {
  return theta.allFinite() && (theta.array() > 0).all() && std::isfinite(1.0 / theta(3));
}

}  // namespace

DynamicsOptions parse_dynamics(const std::string& spec) {
  DynamicsOptions o;
  std::string s = spec;
  const std::string suffix = "-balanced";
  if (s.size() > suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0) {
    o.balanced = true;
    s.resize(s.size() - suffix.size());
  }
  if (s == "none" && !o.balanced) return o;
  if (s == "1" || s == "2") {
    o.order = s == "1" ? 1 : 2;
    return o;
  }
  fail("dynamics '{}': expected none, 1 or 2 (first or second order; 1-balanced or 2-balanced for λ = D/q)", spec);
}

std::string dynamics_name(int order, bool balanced) {
  if (order == 0) return "none";
  return std::to_string(order) + (balanced ? "-balanced" : "");
}

Eigen::VectorXd default_dynamics_parameters() {
  Eigen::VectorXd lt(kDynamicsParameters);
  lt << 0.0, 0.0, 0.0, std::log(100.0);  // θ = (1, 1, 1, 100)
  return lt;
}

Transitions make_transitions(const std::vector<int>& clip_rows, int rows, int order) {
  if (order < 1 || order > 2) fail("dynamics: the order must be 1 or 2 (got {})", order);
  std::vector<int> clips = clip_rows.empty() ? std::vector<int>{rows} : clip_rows;
  Transitions t;
  int start = 0;
  for (int n : clips) {
    if (n < 1) fail("dynamics: a clip of {} rows", n);
    for (int i = 0; i < std::min(n, order); ++i) t.first.push_back(start + i);
    for (int i = order; i < n; ++i) {
      t.output.push_back(start + i);
      std::vector<int> in;
      for (int o = 1; o <= order; ++o) in.push_back(start + i - o);
      t.in.push_back(std::move(in));
    }
    start += n;
  }
  if (start != rows) fail("dynamics: the clips hold {} rows but the model has {}", start, rows);
  if (t.output.empty())
    fail("dynamics of order {} need a clip of at least {} rows (the longest has {})", order, order + 1,
         *std::max_element(clips.begin(), clips.end()));
  return t;
}

GpdmPrior::GpdmPrior(const DynamicsOptions& options, int rows, int latent_dim, double lambda)
    : t_(make_transitions(options.clip_rows, rows, options.order)),
      order_(options.order),
      q_(latent_dim),
      lambda_(lambda) {}

// ---------------------------------------------------------------------------
// L_dyn (M8) and its gradient (M9).  With K = K_d (M × M), A = K⁻¹X_o and
// treating K's entries as free,
//   dL_dyn/dK = G = λ/2 (q K⁻¹ − A Aᵀ)       (d ln|K| = tr(K⁻¹dK),
//                                            d tr(K⁻¹S) = −tr(K⁻¹SK⁻¹dK))
//   ∂L_dyn/∂X_o = λ A                         (the outputs enter tr directly)
// and through (M7), with R = θ1 exp(−θ2/2 d²) and P = G ∘ R:
//   ∂/∂z_i     = −2θ2 Σ_j P_ij (z_i − z_j) + 2θ3 Σ_j G_ij z_j
//                (K_ij and K_ji both move; the diagonal's θ3‖z_i‖² gives
//                 the j = i term of the second sum)
//   ∂/∂ln θ1   = Σ P_ij + 1
//   ∂/∂ln θ2   = −θ2/2 Σ P_ij d²_ij + 1
//   ∂/∂ln θ3   = θ3 Σ G_ij z_iᵀz_j + 1
//   ∂/∂ln θ4   = −θ4⁻¹ tr G + 1
// (each +1 from the prior ln θ_k).  ∂/∂z_i and ∂/∂X_o are then scattered to
// the latent rows they were gathered from: z_t = [x_{t-1}, x_{t-2}], so a
// point gets a share as an output and as each of its inputs.  The first
// points' ½‖x‖² adds x.
// ---------------------------------------------------------------------------
double GpdmPrior::evaluate(const Eigen::MatrixXd& X, const Eigen::VectorXd& log_theta, Eigen::MatrixXd* gX,
                           Eigen::VectorXd* gtheta) const {
  if (log_theta.size() != kDynamicsParameters || !log_theta.allFinite()) return kInf;
  const Eigen::VectorXd theta = log_theta.array().exp();
  if (!finite_theta(theta)) return kInf;
  const Eigen::MatrixXd Z = gather_inputs(t_, X, order_);
  const Eigen::MatrixXd Xo = gather_outputs(t_, X);
  const Eigen::Index M = Z.rows();
  const double q = static_cast<double>(q_);
  const Eigen::MatrixXd D2 = squared_distances(Z, Z);
  const Eigen::MatrixXd R = (theta(0) * (-0.5 * theta(1) * D2.array()).exp()).matrix();
  const Eigen::MatrixXd ZZ = Z * Z.transpose();
  Eigen::MatrixXd L = R + theta(2) * ZZ;
  L.diagonal().array() += 1.0 / theta(3);
  if (!linalg::cholesky(L)) return kInf;
  double logdet = 0.0;
  for (Eigen::Index i = 0; i < M; ++i) logdet += std::log(L(i, i));
  logdet *= 2.0;
  Eigen::MatrixXd B = Xo;
  linalg::solve_lower(L, B, false);  // B = L⁻¹X_o, tr(K⁻¹X_oX_oᵀ) = ‖B‖²
  double first = 0.0;
  for (int i : t_.first) first += X.row(i).squaredNorm();
  const double value = lambda_ * (0.5 * q * logdet + 0.5 * B.squaredNorm()) + 0.5 * first + log_theta.sum();
  if (!std::isfinite(value)) return kInf;
  if (!gX && !gtheta) return value;

  linalg::solve_lower(L, B, true);  // A = K⁻¹X_o
  const Eigen::MatrixXd& A = B;
  Eigen::MatrixXd G = L;
  linalg::inverse_from_cholesky(G);
  linalg::symmetrize_from_lower(G);
  G = 0.5 * lambda_ * (q * G - A * A.transpose());
  const Eigen::MatrixXd P = G.cwiseProduct(R);
  if (gtheta) {
    gtheta->resize(kDynamicsParameters);
    (*gtheta)(0) = P.sum() + 1.0;
    (*gtheta)(1) = -0.5 * theta(1) * P.cwiseProduct(D2).sum() + 1.0;
    (*gtheta)(2) = theta(2) * G.cwiseProduct(ZZ).sum() + 1.0;
    (*gtheta)(3) = -G.trace() / theta(3) + 1.0;
  }
  if (gX) {
    const Eigen::MatrixXd gZ = -2.0 * theta(1) * (P.rowwise().sum().asDiagonal() * Z - P * Z) +
                               2.0 * theta(2) * G * Z;
    const Eigen::MatrixXd gXo = lambda_ * A;
    for (Eigen::Index m = 0; m < M; ++m) {
      const auto& in = t_.in[static_cast<std::size_t>(m)];
      gX->row(t_.output[static_cast<std::size_t>(m)]) += gXo.row(m);
      for (int o = 0; o < order_; ++o) gX->row(in[static_cast<std::size_t>(o)]) += gZ.block(m, o * q_, 1, q_);
    }
    for (int i : t_.first) gX->row(i) += X.row(i);
  }
  return value;
}

// ---------------------------------------------------------------------------
// The mean prediction (M10): x̂ = k_d(z)ᵀ K_d⁻¹ X_o, the GP's posterior mean
// of the next point given the last `order` ones.
// ---------------------------------------------------------------------------

GpdmDynamics::GpdmDynamics(int order, bool balanced, std::vector<int> clip_rows, Eigen::VectorXd log_theta,
                           const Eigen::MatrixXd& latent)
    : order_(order), balanced_(balanced), clip_rows_(std::move(clip_rows)), log_theta_(std::move(log_theta)) {
  if (log_theta_.size() != kDynamicsParameters || !log_theta_.allFinite())
    fail("dynamics: expected {} finite hyperparameters", kDynamicsParameters);
  const Transitions t = make_transitions(clip_rows_, static_cast<int>(latent.rows()), order_);
  const Eigen::VectorXd theta = log_theta_.array().exp();
  if (!finite_theta(theta)) fail("dynamics: the hyperparameters overflow");
  Z_ = gather_inputs(t, latent, order_);
  Eigen::MatrixXd L = dynamics_cross(theta, Z_, Z_);
  L.diagonal().array() += 1.0 / theta(3);
  if (!linalg::cholesky(L)) fail("dynamics: the kernel matrix of the transitions cannot be factored");
  alpha_ = gather_outputs(t, latent);
  linalg::solve_lower(L, alpha_, false);
  linalg::solve_lower(L, alpha_, true);
}

Eigen::RowVectorXd GpdmDynamics::input(const Eigen::MatrixXd& history) const {
  const Eigen::Index q = alpha_.cols();
  if (history.rows() < order_ || history.cols() != q)
    fail("dynamics: the prediction needs the last {} latent points of {} coordinates", order_, q);
  Eigen::RowVectorXd z(order_ * q);
  for (int o = 0; o < order_; ++o) z.segment(o * q, q) = history.row(history.rows() - 1 - o);
  return z;
}

Eigen::RowVectorXd GpdmDynamics::predict_next(const Eigen::MatrixXd& history) const {
  const Eigen::VectorXd theta = log_theta_.array().exp();
  return dynamics_cross(theta, input(history), Z_) * alpha_;
}

// (M11) x̂ = Σ_i α_iᵀ k_d(z, Z_i) with
//   ∂k_d(z, Z_i)/∂z = −θ2 θ1 exp(−θ2/2 ‖z − Z_i‖²) (z − Z_i) + θ3 Z_i,
// so ∂x̂/∂z = αᵀ D, D's row i that derivative.
Eigen::MatrixXd GpdmDynamics::predict_jacobian(const Eigen::MatrixXd& history) const {
  const Eigen::RowVectorXd z = input(history);
  const Eigen::VectorXd theta = log_theta_.array().exp();
  const Eigen::MatrixXd diff = Z_.rowwise() - z;  // Z_i − z
  const Eigen::VectorXd e = theta(0) * (-0.5 * theta(1) * diff.rowwise().squaredNorm().array()).exp();
  Eigen::MatrixXd D = theta(1) * (diff.array().colwise() * e.array()).matrix();
  D += theta(2) * Z_;
  return alpha_.transpose() * D;
}

Eigen::MatrixXd GpdmDynamics::rollout(const Eigen::MatrixXd& history, int steps) const {
  const Eigen::Index q = alpha_.cols();
  Eigen::MatrixXd all(history.rows() + std::max(steps, 0), q);
  all.topRows(history.rows()) = history;
  for (Eigen::Index s = 0; s < steps; ++s) {
    const Eigen::Index at = history.rows() + s;
    all.row(at) = predict_next(all.topRows(at));
  }
  return all.bottomRows(std::max(steps, 0));
}

nlohmann::json GpdmDynamics::to_json() const {
  nlohmann::json lt = nlohmann::json::array();
  for (Eigen::Index i = 0; i < log_theta_.size(); ++i) lt.push_back(log_theta_(i));
  return {{"order", order_}, {"balanced", balanced_}, {"log_theta", lt}, {"clip_rows", clip_rows_}};
}

GpdmDynamics GpdmDynamics::from_json(const nlohmann::json& j, const Eigen::MatrixXd& latent) {
  if (!j.is_object()) fail("gp: field 'dynamics' must be an object");
  auto get = [&](const char* name) -> const nlohmann::json& {
    auto it = j.find(name);
    if (it == j.end()) fail("gp: field 'dynamics' has no '{}'", name);
    return *it;
  };
  const auto& order = get("order");
  if (!order.is_number_integer() || (order.get<long long>() != 1 && order.get<long long>() != 2))
    fail("gp: field 'dynamics.order' must be 1 or 2");
  const auto& balanced = get("balanced");
  if (!balanced.is_boolean()) fail("gp: field 'dynamics.balanced' must be true or false");
  const auto& lt = get("log_theta");
  if (!lt.is_array() || lt.size() != kDynamicsParameters)
    fail("gp: field 'dynamics.log_theta' must be an array of {} numbers", kDynamicsParameters);
  Eigen::VectorXd log_theta(kDynamicsParameters);
  for (int i = 0; i < kDynamicsParameters; ++i) {
    const auto& e = lt[static_cast<std::size_t>(i)];
    if (!e.is_number()) fail("gp: field 'dynamics.log_theta' entry {} is not a number", i);
    log_theta(i) = e.get<double>();
    // As the GP's own log-parameters (gplvm_base.cpp): within ±50.
    if (!std::isfinite(log_theta(i)) || std::abs(log_theta(i)) > 50)
      fail("gp: field 'dynamics.log_theta' entry {} is {}; expected a finite number within ±50", i, log_theta(i));
  }
  const auto& cr = get("clip_rows");
  if (!cr.is_array()) fail("gp: field 'dynamics.clip_rows' must be an array of row counts");
  std::vector<int> clip_rows;
  for (const auto& e : cr) {
    if (!e.is_number_integer() || e.get<long long>() < 1 || e.get<long long>() > 10'000'000)
      fail("gp: field 'dynamics.clip_rows' must hold positive row counts");
    clip_rows.push_back(static_cast<int>(e.get<long long>()));
  }
  try {
    return GpdmDynamics(static_cast<int>(order.get<long long>()), balanced.get<bool>(), std::move(clip_rows),
                        std::move(log_theta), latent);
  } catch (const Error& e) {
    fail("gp: field 'dynamics': {}", e.what());
  }
}

}  // namespace posemap::gp
