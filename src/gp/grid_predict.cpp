#include "gp/grid_predict.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "base/error.h"
#include "gp/linalg.h"

namespace posemap::gp {

namespace {

// OpenBLAS at a fixed thread count for a scope, restored after (also on throw).
class BlasThreads {
 public:
  explicit BlasThreads(int threads) : saved_(linalg::threads()) { linalg::set_threads(threads); }
  ~BlasThreads() { linalg::set_threads(saved_); }
  BlasThreads(const BlasThreads&) = delete;
  BlasThreads& operator=(const BlasThreads&) = delete;

 private:
  int saved_;
};

struct Context {
  const GridBasis& m;
  const Eigen::VectorXd& xs;
  const Eigen::VectorXd& ys;
  const GridPredictOptions& o;
  Eigen::MatrixXd Ex, Ey;  // N × nx, N × ny: e^{−γ/2 (g − x_i)²} per grid coordinate g
  double alpha = 0, self = 0;
  double cut2 = std::numeric_limits<double>::infinity();  // keep i when d² < cut2
};

struct Workspace {
  std::vector<int> S;
  Eigen::MatrixXd ex, ey, K, Kss, C, Ws;
};

// Lower triangle of (K⁻¹)_SS (S ascending, so it stays lower).
void gather_kinv(const Eigen::MatrixXd& Kinv, const std::vector<int>& S, Eigen::MatrixXd& out) {
  const auto s = static_cast<Eigen::Index>(S.size());
  out.resize(s, s);
  for (Eigen::Index jj = 0; jj < s; ++jj) {
    const double* col = Kinv.col(S[static_cast<std::size_t>(jj)]).data();
    for (Eigen::Index ii = jj; ii < s; ++ii) out(ii, jj) = col[S[static_cast<std::size_t>(ii)]];
  }
}

void compute_tile(const Context& c, int ix0, int iy0, int nx, int ny, Workspace& w, GridTile& t) {
  const Eigen::MatrixXd& X = *c.m.points;
  const auto N = static_cast<int>(X.rows());
  const double x0 = c.xs.segment(ix0, nx).minCoeff(), x1 = c.xs.segment(ix0, nx).maxCoeff();
  const double y0 = c.ys.segment(iy0, ny).minCoeff(), y1 = c.ys.segment(iy0, ny).maxCoeff();
  // Training points within R of the tile's rectangle (the others' k ≤ ατ at
  // every cell of it).
  w.S.clear();
  for (int i = 0; i < N; ++i) {
    double dx = std::max({0.0, x0 - X(i, 0), X(i, 0) - x1});
    double dy = std::max({0.0, y0 - X(i, 1), X(i, 1) - y1});
    if (dx * dx + dy * dy < c.cut2) w.S.push_back(i);
  }
  const auto s = static_cast<Eigen::Index>(w.S.size());
  const bool all = s == N;
  const Eigen::Index T = static_cast<Eigen::Index>(nx) * ny;
  t.ix0 = ix0;
  t.iy0 = iy0;
  t.nx = nx;
  t.ny = ny;
  t.kept = static_cast<int>(s);
  // k(x_cell, x_S) as s × T: α · Ex · Ey (separable RBF).
  w.ex.resize(s, nx);
  w.ey.resize(s, ny);
  for (Eigen::Index j = 0; j < s; ++j) {
    auto i = w.S[static_cast<std::size_t>(j)];
    for (int a = 0; a < nx; ++a) w.ex(j, a) = c.Ex(i, ix0 + a);
    for (int b = 0; b < ny; ++b) w.ey(j, b) = c.Ey(i, iy0 + b);
  }
  w.K.resize(s, T);
  for (int b = 0; b < ny; ++b)
    for (int a = 0; a < nx; ++a)
      w.K.col(static_cast<Eigen::Index>(b) * nx + a) = c.alpha * w.ex.col(a).cwiseProduct(w.ey.col(b));
  if (c.o.features) {
    const Eigen::MatrixXd& W = *c.m.weights;
    const Eigen::MatrixXd* Ws = &W;
    if (!all) {
      w.Ws.resize(s, W.cols());
      for (Eigen::Index j = 0; j < s; ++j) w.Ws.row(j) = W.row(w.S[static_cast<std::size_t>(j)]);
      Ws = &w.Ws;
    }
    linalg::gemm_tn(w.K, *Ws, t.features);  // T × D
    t.features.rowwise() += c.m.mean->transpose();
  }
  if (c.o.variance) {
    const Eigen::MatrixXd& Kinv = *c.m.quad;
    const bool factored = all && (c.m.cholesky || c.m.quad_factor);
    if (!factored) gather_kinv(Kinv, w.S, w.Kss);
    t.variance.resize(T);
    bool done = false;
    if (s == 0) {
      t.variance.setConstant(c.self);
      done = true;
    } else if (all && c.m.cholesky) {
      // Every point kept: ‖L⁻¹k‖² with K's own Cholesky factor (N²T flops,
      // no explicit inverse), in place: k is not needed after this.
      linalg::solve_lower(*c.m.cholesky, w.K, false);
      t.variance = c.self - w.K.colwise().squaredNorm().transpose().array();
      done = true;
    } else if (all && c.m.quad_factor) {
      // Every inducing input kept: ‖Rᵀk‖² with P = RRᵀ (s²T flops, half
      // of the product's), in place: k is not needed after this.
      linalg::trmm_lower_transposed(*c.m.quad_factor, w.K);
      t.variance = c.self - w.K.colwise().squaredNorm().transpose().array();
      done = true;
    } else if (s < 3 * T) {
      // kᵀ(K⁻¹)_SS k = ‖Lᵀk‖² with (K⁻¹)_SS = LLᵀ: s³/3 + s²T flops
      // instead of the product's 2s²T when the tile has many cells.
      if (linalg::cholesky(w.Kss)) {
        linalg::trmm_lower_transposed(w.Kss, w.K);  // in place, as above
        t.variance = c.self - w.K.colwise().squaredNorm().transpose().array();
        done = true;
      } else {
        // Not positive definite in floating point: the product below.
        gather_kinv(Kinv, w.S, w.Kss);
      }
    }
    if (!done) {
      linalg::symm_lower(w.Kss, w.K, w.C);  // (K⁻¹)_SS k, s × T
      for (Eigen::Index q = 0; q < T; ++q) t.variance(q) = c.self - w.C.col(q).dot(w.K.col(q));
    }
    t.variance = t.variance.cwiseMax(std::numeric_limits<double>::min());
  }
}

}  // namespace

GridPredictInfo predict_grid_tiles(const LatentGp& model, const Eigen::VectorXd& xs,
                                   const Eigen::VectorXd& ys, const GridPredictOptions& options,
                                   const GridTileSink& sink) {
  if (model.latent_dim() != 2)
    fail("grid prediction needs a 2-D latent space; this model has {} latent dimension(s)",
         model.latent_dim());
  const GridBasis basis = model.grid_basis();
  const auto nx = static_cast<int>(xs.size()), ny = static_cast<int>(ys.size());
  GridPredictInfo info;
  if (nx == 0 || ny == 0) return info;
  if (!xs.allFinite() || !ys.allFinite()) fail("grid coordinates must be finite");
  const Eigen::MatrixXd& X = *basis.points;
  const auto N = static_cast<int>(X.rows());
  Context c{basis, xs, ys, options, {}, {}, basis.alpha, basis.alpha + basis.noise};
  const double gamma = basis.gamma, alpha = basis.alpha, pn = basis.quad_norm;
  if (options.tolerance > 0 && N > 0) {
    // ‖P‖ α² n τ (2 + τ) ≤ tolerance · β⁻¹ (see the header; ‖P‖ ≤ β for
    // the dense model).
    double tau = options.tolerance * basis.noise / (pn * alpha * alpha * N * 3.0);
    tau = std::min(tau, 1.0);
    c.cut2 = 2.0 * std::log(1.0 / tau) / gamma;
    info.cutoff = tau;
    info.variance_bound = pn * alpha * alpha * N * tau * (2.0 + tau);
    info.feature_bound = alpha * tau * basis.weights->cwiseAbs().colwise().sum().maxCoeff();
  }
  c.Ex.resize(N, nx);
  c.Ey.resize(N, ny);
  for (int a = 0; a < nx; ++a) c.Ex.col(a) = (-0.5 * gamma * (X.col(0).array() - xs(a)).square()).exp();
  for (int b = 0; b < ny; ++b) c.Ey.col(b) = (-0.5 * gamma * (X.col(1).array() - ys(b)).square()).exp();

  int side = options.tile;
  if (side <= 0) {
    // About a quarter of the cut-off radius: small enough that S stays
    // local, at least 8×8 cells so each GEMM has rows to work on.
    double h = std::numeric_limits<double>::infinity();
    if (nx > 1) h = std::min(h, std::abs(xs(nx - 1) - xs(0)) / (nx - 1));
    if (ny > 1) h = std::min(h, std::abs(ys(ny - 1) - ys(0)) / (ny - 1));
    side = 32;
    if (std::isfinite(c.cut2) && std::isfinite(h) && h > 0)
      side = static_cast<int>(std::clamp(0.25 * std::sqrt(c.cut2) / h, 8.0, 32.0));
  }
  const int tx = (nx + side - 1) / side, ty = (ny + side - 1) / side;
  const int tiles = tx * ty;
  info.tiles = tiles;

  BlasThreads blas(1);
  std::atomic<int> next{0};
  std::atomic<bool> stop{false};
  std::atomic<long long> kept_total{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    Workspace w;
    GridTile t;
    for (;;) {
      int k = next.fetch_add(1);
      if (k >= tiles || stop.load()) return;
      int ix0 = (k % tx) * side, iy0 = (k / tx) * side;
      try {
        compute_tile(c, ix0, iy0, std::min(side, nx - ix0), std::min(side, ny - iy0), w, t);
        kept_total += t.kept;
        sink(t);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        stop = true;
        return;
      }
    }
  };
  const int workers = std::clamp(options.threads, 1, tiles);
  if (workers == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int i = 0; i < workers; ++i) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  }
  if (error) std::rethrow_exception(error);
  info.kept_fraction = N > 0 ? static_cast<double>(kept_total.load()) / (static_cast<double>(tiles) * N) : 1.0;
  return info;
}

GridPrediction predict_grid(const LatentGp& model, const Eigen::VectorXd& xs, const Eigen::VectorXd& ys,
                            const GridPredictOptions& options) {
  const Eigen::Index nx = xs.size(), cells = xs.size() * ys.size();
  GridPrediction out;
  if (options.features) out.features.resize(cells, model.features());
  if (options.variance) out.variance.resize(cells);
  out.info = predict_grid_tiles(model, xs, ys, options, [&](const GridTile& t) {
    for (int ly = 0; ly < t.ny; ++ly)
      for (int lx = 0; lx < t.nx; ++lx) {
        Eigen::Index local = static_cast<Eigen::Index>(ly) * t.nx + lx;
        Eigen::Index cell = static_cast<Eigen::Index>(t.iy0 + ly) * nx + t.ix0 + lx;
        if (options.features) out.features.row(cell) = t.features.row(local);
        if (options.variance) out.variance(cell) = t.variance(local);
      }
  });
  return out;
}

double height_from_variance(const LatentGp& model, double x, double y, double variance) {
  return -0.5 * static_cast<double>(model.modelled_features()) * std::log(variance) -
         0.5 * (x * x + y * y);
}

Eigen::VectorXd height_grid(const LatentGp& model, const Eigen::VectorXd& xs, const Eigen::VectorXd& ys,
                            int threads) {
  GridPredictOptions o;
  o.features = false;
  o.threads = threads;
  GridPrediction p = predict_grid(model, xs, ys, o);
  const Eigen::Index nx = xs.size();
  Eigen::VectorXd h(p.variance.size());
  for (Eigen::Index c = 0; c < h.size(); ++c)
    h(c) = height_from_variance(model, xs(c % nx), ys(c / nx), p.variance(c));
  return h;
}

}  // namespace posemap::gp
