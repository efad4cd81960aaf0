#include "gp/projection.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <thread>
#include <vector>

#include "base/error.h"
#include "gp/lbfgs.h"

namespace posemap::gp {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// For a pose y (centred: y_c) and x with k = k_x, a = K⁻¹k,
// σ² = k(x,x) − kᵀa, s² = σ² + σ₀², r = y_c − (K⁻¹Y)ᵀk, e = ‖W r‖²:
//   φ(x) = e/(2s²) + D/2 ln s² + ½‖x‖².
// With J = ∂k/∂x (rows −γ k_i (x − x_i)ᵀ): ∂s²/∂x = −2 Jᵀa and
// ∂e/∂x = −2 Jᵀ (K⁻¹Y) W² r, so
//   ∂φ/∂x = ∂e/(2s²) + (D/(2s²) − e/(2s⁴)) ∂s² + x.
struct Projection {
  const Sgplvm& m;
  Eigen::RowVectorXd yc;
  const Eigen::VectorXd& w2;
  double floor;

  // e(x) = ‖W (y − f(x))‖².
  double residual(const Eigen::VectorXd& x) const {
    const RbfKernel k = m.kernel();
    Eigen::VectorXd d2 = (m.latent().rowwise() - x.transpose()).rowwise().squaredNorm();
    Eigen::VectorXd kx = k.alpha * (-0.5 * k.gamma * d2.array()).exp();
    Eigen::VectorXd r = yc.transpose() - m.kinv_y().transpose() * kx;
    return r.dot(w2.cwiseProduct(r));
  }

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd* grad) const {
    return projection_phi(ProjectionBasis{m.latent(), m.kinv(), m.kinv_y(), m.kernel(), m.modelled_features(), floor},
                          yc, w2, x, grad);
  }
};

}  // namespace

// φ(x) and ∂φ/∂x as derived above, for either basis.
double projection_phi(const ProjectionBasis& b, const Eigen::RowVectorXd& yc, const Eigen::VectorXd& w2,
                      const Eigen::VectorXd& x, Eigen::VectorXd* grad) {
  const RbfKernel& k = b.kernel;
  Eigen::VectorXd d2 = (b.centres.rowwise() - x.transpose()).rowwise().squaredNorm();
  Eigen::VectorXd kx = k.alpha * (-0.5 * k.gamma * d2.array()).exp();
  Eigen::VectorXd a = b.P * kx;
  double sigma2 = k.self() - kx.dot(a);
  if (!(sigma2 > 1e-300) || !std::isfinite(sigma2)) return kInf;
  double s2 = sigma2 + b.floor;
  Eigen::VectorXd r = yc.transpose() - b.C.transpose() * kx;
  Eigen::VectorXd wr = w2.cwiseProduct(r);
  double e = r.dot(wr);
  const double D = static_cast<double>(b.modelled_features);
  double phi = e / (2 * s2) + 0.5 * D * std::log(s2) + 0.5 * x.squaredNorm();
  if (grad) {
    // Jᵀ v = −γ Σ_i k_i v_i (x − c_i).
    auto jt = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
      Eigen::VectorXd kv = kx.cwiseProduct(v);
      return -k.gamma * (kv.sum() * x - b.centres.transpose() * kv);
    };
    Eigen::VectorXd ds2 = -2.0 * jt(a);
    Eigen::VectorXd de = -2.0 * jt(b.C * wr);
    *grad = de / (2 * s2) + (0.5 * D / s2 - e / (2 * s2 * s2)) * ds2 + x;
  }
  return phi;
}

Eigen::MatrixXd project_features(const LatentGp& model, const Eigen::MatrixXd& features, const ProjectOptions& o) {
  if (const auto* dense = dynamic_cast<const Sgplvm*>(&model)) return project_features(*dense, features, o);
  if (const auto* sparse = dynamic_cast<const SparseSgplvm*>(&model)) return project_features(*sparse, features, o);
  fail("the inverse mapping does not know GP kind '{}'", model_kind_name(model.kind()));
}

Eigen::MatrixXd project_features(const SparseSgplvm& m, const Eigen::MatrixXd& features, const ProjectOptions& o) {
  if (features.cols() != m.features())
    fail("poses have {} features; the model has {}", features.cols(), m.features());
  const GridBasis g = m.grid_basis();
  const ProjectionBasis basis{*g.points, *g.quad, *g.weights, m.kernel(), m.modelled_features(), 0.0};
  const Eigen::VectorXd w2 = m.scales().array().square();
  const Eigen::MatrixXd& X = m.latent();
  const Eigen::MatrixXd& Y = m.centred_data();
  OptimizerOptions oo;
  oo.max_iterations = std::max(1, o.max_iterations);
  oo.x_tolerance = 1e-9;
  oo.f_tolerance = 1e-10;
  const int n_starts = std::clamp(o.starts, 1, m.rows());
  Eigen::MatrixXd out(features.rows(), m.latent_dim());
  for (Eigen::Index r = 0; r < features.rows(); ++r) {
    if (!features.row(r).allFinite()) fail("pose {} has a non-finite feature", r + 1);
    const Eigen::RowVectorXd yc = features.row(r) - m.mean().transpose();
    auto phi = [&](const Eigen::VectorXd& x, Eigen::VectorXd* grad) { return projection_phi(basis, yc, w2, x, grad); };
    Eigen::VectorXd dist = ((Y.rowwise() - yc).array().square().rowwise() * w2.transpose().array()).rowwise().sum();
    std::vector<Eigen::Index> order(static_cast<std::size_t>(m.rows()));
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + n_starts, order.end(), [&](Eigen::Index a, Eigen::Index b) {
      return dist(a) < dist(b) || (dist(a) == dist(b) && a < b);
    });
    double best = kInf;
    Eigen::VectorXd best_x = X.row(order[0]).transpose();
    for (int s = 0; s < n_starts; ++s) {
      Eigen::VectorXd x0 = X.row(order[static_cast<std::size_t>(s)]).transpose();
      if (!std::isfinite(phi(x0, nullptr))) continue;
      OptimizerResult res = lbfgs(phi, x0, oo);
      if (res.objective < best) {
        best = res.objective;
        best_x = res.x;
      }
    }
    out.row(r) = best_x.transpose();
    if (o.progress) o.progress(static_cast<long>(r + 1));
  }
  return out;
}

double projection_noise_floor(const Sgplvm& m) {
  const Eigen::MatrixXd& Kinv = m.kinv();
  const Eigen::MatrixXd& KinvY = m.kinv_y();
  const Eigen::VectorXd w2 = m.scales().array().square();
  double sum = 0.0;
  for (Eigen::Index i = 0; i < KinvY.rows(); ++i) {
    const double d = Kinv(i, i);
    if (!(d > 0)) continue;
    sum += (KinvY.row(i).array().square() * w2.transpose().array()).sum() / (d * d);
  }
  return sum / (static_cast<double>(KinvY.rows()) * static_cast<double>(std::max(1, m.modelled_features())));
}

double projection_log_likelihood(const Sgplvm& m, const Eigen::RowVectorXd& y, const Eigen::RowVectorXd& x,
                                 bool noise_floor) {
  const Eigen::VectorXd w2 = m.scales().array().square();
  Projection p{m, y - m.mean().transpose(), w2, noise_floor ? projection_noise_floor(m) : 0.0};
  return -p(x.transpose(), nullptr);
}

ObjectiveFn projection_objective(const Sgplvm& m, const Eigen::RowVectorXd& y, bool noise_floor) {
  auto w2 = std::make_shared<Eigen::VectorXd>(m.scales().array().square());
  Projection p{m, y - m.mean().transpose(), *w2, noise_floor ? projection_noise_floor(m) : 0.0};
  return [p, w2](const Eigen::VectorXd& x, Eigen::VectorXd* g) { return p(x, g); };
}

namespace {

// Runs run(begin, end, report) over `threads` contiguous runs of [0, M)
// (contiguous, so warm starts hold within a run); the caller's thread takes
// the first and reports.  The first exception is rethrown after all stop;
// run must stop early once another has failed (it sees `failed`).
template <typename Run>
void in_contiguous_runs(Eigen::Index M, int threads, Run&& run) {
  if (threads == 1) {
    run(0, M, true);
    return;
  }
  std::vector<std::thread> pool;
  std::exception_ptr error;
  std::mutex error_mutex;
  auto guarded = [&](Eigen::Index b, Eigen::Index e, bool report) {
    try {
      run(b, e, report);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  };
  for (int t = 1; t < threads; ++t)
    pool.emplace_back([&, t] { guarded(M * t / threads, M * (t + 1) / threads, false); });
  guarded(0, M / threads, true);
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace

Eigen::MatrixXd project_features(const Sgplvm& m, const Eigen::MatrixXd& features, const ProjectOptions& o) {
  if (features.cols() != m.features())
    fail("poses have {} features; the model has {}", features.cols(), m.features());
  for (Eigen::Index r = 0; r < features.rows(); ++r)
    if (!features.row(r).allFinite()) fail("pose {} has a non-finite feature", r + 1);
  const Eigen::VectorXd w2 = m.scales().array().square();
  const double floor = o.noise_floor ? projection_noise_floor(m) : 0.0;
  const Eigen::MatrixXd& X = m.latent();
  const Eigen::MatrixXd& Y = m.centred_data();
  const int N = m.rows();
  // The scaled training rows, for the nearest-row search.
  const Eigen::MatrixXd Ys = Y.array().rowwise() * w2.transpose().array().sqrt();
  const Eigen::VectorXd Ys_norm = Ys.rowwise().squaredNorm();
  OptimizerOptions oo;
  oo.max_iterations = std::max(1, o.max_iterations);
  oo.x_tolerance = 1e-9;
  oo.f_tolerance = 1e-10;
  const int n_starts = std::clamp(o.starts, 1, N);
  Eigen::MatrixXd out(features.rows(), m.latent_dim());

  auto solve = [&](Eigen::Index r, const Eigen::VectorXd* previous) {
    Projection p{m, features.row(r) - m.mean().transpose(), w2, floor};
    Eigen::RowVectorXd ys = p.yc.array() * w2.transpose().array().sqrt();
    Eigen::VectorXd dist = Ys_norm - 2.0 * (Ys * ys.transpose());  // + ‖ys‖², the same for all rows
    std::vector<int> order(static_cast<size_t>(N));
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + n_starts, order.end(),
                      [&](int a, int b) { return dist(a) < dist(b) || (dist(a) == dist(b) && a < b); });
    std::vector<Eigen::VectorXd> starts;
    if (previous) starts.push_back(*previous);
    for (int s = 0; s < n_starts; ++s) starts.push_back(X.row(order[static_cast<size_t>(s)]).transpose());
    // The pose's own floor: its scaled residual per feature at the best
    // start, e(x₀)/D, if larger than the model's σ₀² (docs/inverse-mapping.md).
    double e_start = kInf;
    Eigen::VectorXd best_start = starts.front();
    for (const Eigen::VectorXd& x0 : starts) {
      double e0 = p.residual(x0);
      if (e0 < e_start) {
        e_start = e0;
        best_start = x0;
      }
    }
    if (o.noise_floor && std::isfinite(e_start))
      p.floor = std::max(floor, e_start / static_cast<double>(std::max(1, m.modelled_features())));
    double best = kInf;
    Eigen::VectorXd best_x = best_start;
    std::vector<Eigen::VectorXd> done;
    for (size_t si = 0; si < starts.size(); ++si) {
      const Eigen::VectorXd& x0 = starts[si];
      double f0 = p(x0, nullptr);
      if (!std::isfinite(f0)) continue;
      // With a warm start, the previous frame's point and the nearest row
      // are always optimised, a further start only when it begins below the
      // best so far: the warm start is usually the answer, and this is what
      // makes runs of frames fast.
      if (previous && si >= 2 && f0 >= best) continue;
      if (f0 < best) {
        best = f0;
        best_x = x0;
      }
      OptimizerResult res = lbfgs(p, x0, oo);
      // A start that lands where another already did adds nothing.
      bool seen = false;
      for (const auto& d : done) seen = seen || (d - res.x).norm() < 1e-6;
      done.push_back(res.x);
      if (!seen && res.objective < best) {
        best = res.objective;
        best_x = res.x;
      }
    }
    // The guard: never a reconstruction worse than the best start's.
    if (o.noise_floor && p.residual(best_x) > e_start) best_x = best_start;
    out.row(r) = best_x.transpose();
  };

  const Eigen::Index M = features.rows();
  int threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = static_cast<int>(std::clamp<Eigen::Index>(threads, 1, std::max<Eigen::Index>(1, M / 8)));
  std::atomic<long> finished{0};
  std::atomic<bool> failed{false};
  auto run = [&](Eigen::Index begin, Eigen::Index end, bool report) {
    Eigen::VectorXd prev;
    try {
      for (Eigen::Index r = begin; r < end && !failed.load(); ++r) {
        solve(r, o.sequential && r > begin ? &prev : nullptr);
        if (o.sequential) prev = out.row(r).transpose();
        long n = ++finished;
        if (report && o.progress) o.progress(n);
      }
    } catch (...) {
      failed = true;
      throw;
    }
  };
  in_contiguous_runs(M, threads, run);
  if (o.progress) o.progress(finished.load());
  return out;
}

}  // namespace posemap::gp
