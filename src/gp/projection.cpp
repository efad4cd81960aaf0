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
#include "base/parallel.h"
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

namespace {

// Where the sparse model's starts come from without a pass over all N rows
// per frame: each training row belongs to the cell of its nearest inducing
// input in latent space (found once per call, O(N·M·q) in blocks on the
// threads), and each inducing input z has its predicted pose f(z).  A pose
// y looks at the kCells inducing inputs whose f(z) is nearest to y in the
// scaled features (O(M·D)), then at the rows of their cells, and takes the
// nearest of those.  A cell keeps at most kPerCell of its rows, evenly
// through them in row order (consecutive frames are alike, and so are the
// tiled bench rows), as scaled feature columns side by side: the cost per
// frame is then O(M·D + kCells·kPerCell·D) whatever N, reading memory in
// order (the model's Y is column-major: a row is D reads N apart).
constexpr int kCells = 4;
constexpr int kPerCell = 128;

}  // namespace

SparseStartIndex SparseStartIndex::build(const SparseSgplvm& m, int threads) {
  SparseStartIndex s;
  const Eigen::VectorXd w = m.scales();
  s.w = w;
  const Eigen::MatrixXd& Z = m.inducing_inputs();
  const Eigen::MatrixXd& X = m.latent();
  const Eigen::Index M = Z.rows(), N = X.rows();
  Eigen::MatrixXd F;
  m.predict(Z, &F, nullptr);
  s.fz = (F.rowwise() - m.mean().transpose()).array().rowwise() * w.transpose().array();
  std::vector<int> cell(static_cast<std::size_t>(N));
  const Eigen::Index block = 4096, q = Z.cols();
  // Z by rows (q values side by side) for the inner loop over inducing inputs.
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Zr = Z;
  parallel_for(static_cast<int>((N + block - 1) / block), threads, [&](int b) {
    const Eigen::Index i0 = b * block, n = std::min(block, N - i0);
    std::vector<double> x(static_cast<std::size_t>(q));
    for (Eigen::Index i = i0; i < i0 + n; ++i) {
      for (Eigen::Index c = 0; c < q; ++c) x[static_cast<std::size_t>(c)] = X(i, c);
      double best_d = kInf;
      int best = 0;
      for (Eigen::Index k = 0; k < M; ++k) {
        const double* z = Zr.data() + k * q;
        double d = 0;
        for (Eigen::Index c = 0; c < q; ++c) d += (z[c] - x[static_cast<std::size_t>(c)]) * (z[c] - x[static_cast<std::size_t>(c)]);
        if (d < best_d) best_d = d, best = static_cast<int>(k);
      }
      cell[static_cast<std::size_t>(i)] = best;
    }
  });
  // Counting sort of the rows by cell (row order kept within a cell).
  std::vector<int> first(static_cast<std::size_t>(M + 1), 0), by_cell(static_cast<std::size_t>(N));
  for (int c : cell) ++first[static_cast<std::size_t>(c) + 1];
  for (Eigen::Index k = 0; k < M; ++k) first[static_cast<std::size_t>(k + 1)] += first[static_cast<std::size_t>(k)];
  std::vector<int> at(first.begin(), first.end() - 1);
  for (Eigen::Index i = 0; i < N; ++i) by_cell[static_cast<std::size_t>(at[static_cast<std::size_t>(cell[static_cast<std::size_t>(i)])]++)] = static_cast<int>(i);
  s.first.push_back(0);
  for (Eigen::Index k = 0; k < M; ++k) {
    const std::size_t f = static_cast<std::size_t>(first[static_cast<std::size_t>(k)]);
    const std::size_t n = static_cast<std::size_t>(first[static_cast<std::size_t>(k + 1)]) - f;
    const std::size_t keep = std::min<std::size_t>(n, kPerCell);
    for (std::size_t j = 0; j < keep; ++j) s.rows.push_back(by_cell[f + j * n / keep]);
    s.first.push_back(static_cast<int>(s.rows.size()));
  }
  const Eigen::MatrixXd& Y = m.centred_data();
  // Gathered by blocks of kept rows a feature at a time: each read is one
  // cache line of Y's column, each block of ys stays in cache.
  const Eigen::Index kept = static_cast<Eigen::Index>(s.rows.size()), D = Y.cols(), per = 256;
  s.ys.resize(D, kept);
  parallel_for(static_cast<int>((kept + per - 1) / per), threads, [&](int b) {
    const Eigen::Index p0 = b * per, p1 = std::min(kept, p0 + per);
    for (Eigen::Index k = 0; k < D; ++k) {
      const double* col = Y.data() + k * Y.rows();
      for (Eigen::Index p = p0; p < p1; ++p) s.ys(k, p) = col[s.rows[static_cast<std::size_t>(p)]] * w(k);
    }
  });
  return s;
}

std::vector<int> SparseStartIndex::near(const Eigen::RowVectorXd& yc, int count) const {
  const Eigen::VectorXd ys = yc.transpose().cwiseProduct(w);
  const Eigen::VectorXd dz = (fz.rowwise() - ys.transpose()).rowwise().squaredNorm();
  std::vector<int> order(static_cast<std::size_t>(dz.size()));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return dz(a) < dz(b) || (dz(a) == dz(b) && a < b); });
  // Cells until kCells are searched and they hold enough rows (an empty cell adds none).
  std::vector<int> out;
  for (std::size_t t = 0; t < order.size() && (t < kCells || static_cast<int>(out.size()) < count); ++t) {
    const auto c = static_cast<std::size_t>(order[t]);
    for (int k = first[c]; k < first[c + 1]; ++k) out.push_back(k);
  }
  return out;
}

namespace {

// The `count` nearest training rows to the pose yc (centred) in W y: of
// every row (exhaustive) or of the index's rows near it (ties by row).
std::vector<int> start_rows(const SparseSgplvm& m, const SparseStartIndex& s, bool exhaustive, const Eigen::VectorXd& w2,
                            const Eigen::RowVectorXd& yc, int count) {
  std::vector<std::pair<double, int>> d;
  if (exhaustive) {
    const Eigen::VectorXd dist =
        ((m.centred_data().rowwise() - yc).array().square().rowwise() * w2.transpose().array()).rowwise().sum();
    for (Eigen::Index i = 0; i < dist.size(); ++i) d.emplace_back(dist(i), static_cast<int>(i));
  } else {
    const Eigen::VectorXd ys = yc.transpose().cwiseProduct(s.w);
    for (int k : s.near(yc, count)) d.emplace_back((s.ys.col(k) - ys).squaredNorm(), s.rows[static_cast<std::size_t>(k)]);
  }
  count = std::min<int>(count, static_cast<int>(d.size()));
  std::partial_sort(d.begin(), d.begin() + count, d.end());
  std::vector<int> out;
  for (int k = 0; k < count; ++k) out.push_back(d[static_cast<std::size_t>(k)].second);
  return out;
}

}  // namespace

Eigen::MatrixXd project_features(const SparseSgplvm& m, const Eigen::MatrixXd& features, const ProjectOptions& o) {
  if (features.cols() != m.features())
    fail("poses have {} features; the model has {}", features.cols(), m.features());
  for (Eigen::Index r = 0; r < features.rows(); ++r)
    if (!features.row(r).allFinite()) fail("pose {} has a non-finite feature", r + 1);
  const GridBasis g = m.grid_basis();
  const ProjectionBasis basis{*g.points, *g.quad, *g.weights, m.kernel(), m.modelled_features(), 0.0};
  const Eigen::VectorXd w2 = m.scales().array().square();
  const Eigen::MatrixXd& X = m.latent();
  OptimizerOptions oo;
  oo.max_iterations = std::max(1, o.max_iterations);
  oo.x_tolerance = 1e-9;
  oo.f_tolerance = 1e-10;
  const int n_starts = std::clamp(o.starts, 1, m.rows());
  int threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const SparseStartIndex cells = o.exhaustive_starts ? SparseStartIndex{} : SparseStartIndex::build(m, threads);
  Eigen::MatrixXd out(features.rows(), m.latent_dim());
  auto solve = [&](Eigen::Index r) {
    const Eigen::RowVectorXd yc = features.row(r) - m.mean().transpose();
    auto phi = [&](const Eigen::VectorXd& x, Eigen::VectorXd* grad) { return projection_phi(basis, yc, w2, x, grad); };
    const std::vector<int> starts = start_rows(m, cells, o.exhaustive_starts, w2, yc, n_starts);
    double best = kInf;
    Eigen::VectorXd best_x = X.row(starts[0]).transpose();
    for (int i : starts) {
      Eigen::VectorXd x0 = X.row(i).transpose();
      if (!std::isfinite(phi(x0, nullptr))) continue;
      // Done once an iteration gains less than 1e-10 of |φ|: on φ's flat
      // floors the tolerances above cost 40 line-search probes per step for
      // gains of 1e-11 (bench_project: a third of the evaluations, φ within
      // 4e-11 relative of the tight answer).
      OptimizerOptions own = oo;
      double last = kInf;
      own.callback = [&last](const IterationInfo& it) {
        const bool gaining = last - it.objective >= 1e-10 * std::max(1.0, std::abs(it.objective));
        last = it.objective;
        return gaining;
      };
      OptimizerResult res = lbfgs(phi, x0, own);
      if (res.objective < best) {
        best = res.objective;
        best_x = res.x;
      }
    }
    out.row(r) = best_x.transpose();
  };
  // Rows in blocks of 16 over the threads; each row's answer is its own, so
  // the result is the same for any thread count.  Progress on the caller's thread.
  const Eigen::Index R = features.rows(), per = 16;
  const std::thread::id caller = std::this_thread::get_id();
  std::atomic<long> finished{0};
  parallel_for(static_cast<int>((R + per - 1) / per), threads, [&](int b) {
    for (Eigen::Index r = b * per; r < std::min(R, (b + 1) * per); ++r) solve(r);
    const long n = finished += static_cast<long>(std::min(R, (b + 1) * per) - b * per);
    if (o.progress && std::this_thread::get_id() == caller) o.progress(n);
  });
  if (o.progress) o.progress(finished.load());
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
