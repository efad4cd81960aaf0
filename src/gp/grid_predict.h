// f(x) and σ²(x) (eqs. 6-8) on a rectangular grid of a 2-D latent space,
// fast and exact to a stated bound, for any LatentGp through its GridBasis
// (written below for the dense model: points X, weights K⁻¹Y, P = K⁻¹; the
// sparse model's points are its M inducing inputs, so a cell costs
// O(M·(M + D)) whatever N).
//
// Why not low rank: trained models put the length scale 1/√γ far below the
// latent box (CMU 131_01: γ ≈ 51, box ≈ 4 × 3.7, i.e. ~28 length scales per
// axis), so the kernel rows k_x over the box have numerical rank ≈ N and a
// Chebyshev interpolation of the 1-D factors at r = 64 nodes still errs by
// 3e-5 (measured) — no gain at G = 100.  What such models do have is locality:
// k(x, x_i) = α e^{−γ/2‖x − x_i‖²} is below α·τ beyond a radius R with
// γR²/2 = ln(1/τ).
//
// So the grid is cut into tiles of cells; for each tile only the training
// points S within R of the tile's rectangle are kept, and
//   f(x)  = μ + Σ_{i∈S} k(x, x_i) (K⁻¹Y)_i
//   σ²(x) = α + β⁻¹ − Σ_{i,j∈S} k(x, x_i) (K⁻¹)_ij k(x, x_j)
// with one OpenBLAS GEMM / SYMM per tile (k from separable exponentials:
// 2·G·N exp calls in all).  A model with a long length scale simply keeps
// every point (the direct formula, same code).
//
// Truncation bounds (rounding aside), every dropped k_i ≤ ατ:
//   |δf_d| ≤ ατ ‖(K⁻¹Y)_{·d}‖₁
//   |δσ²|  ≤ ‖K⁻¹‖₂ (2‖k_S‖‖k_S̄‖ + ‖k_S̄‖²) ≤ β α² N τ (2 + τ)
// (‖K⁻¹‖₂ ≤ β since K ⪰ β⁻¹I; ‖k‖ ≤ α√N; for another basis ‖P‖₂ takes
// β's place: GridBasis::quad_norm).  τ is chosen so the σ² bound is
// `tolerance` × β⁻¹, and σ² ≥ β⁻¹, so it is a bound on the relative error.
//
// Tiles are computed independently (OpenBLAS at one thread inside each), so
// the result is bit-identical for any thread count.
#pragma once

#include <Eigen/Core>

#include <functional>

#include "gp/latent_gp.h"

namespace posemap::gp {

struct GridPredictOptions {
  bool features = true;      // f(x) (mean added)
  bool variance = true;      // σ²(x)
  // Truncation bound on σ² relative to β⁻¹ (≤ σ²), so on σ²'s relative error;
  // 1e-10 is below the rounding of the K⁻¹ form itself (measured ~2e-10).
  // 0: keep every point.
  double tolerance = 1e-10;
  int threads = 1;           // workers (each runs OpenBLAS at one thread)
  int tile = 0;              // tile side in cells; 0: automatic
};

// A rectangle of cells [ix0, ix0 + nx) × [iy0, iy0 + ny); its local cell
// (lx, ly) is row ly·nx + lx.
struct GridTile {
  int ix0 = 0, iy0 = 0, nx = 0, ny = 0;
  int kept = 0;              // training points used for this tile
  // nx·ny × D, if requested; row-major, so a cell's features are contiguous.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> features;
  Eigen::VectorXd variance;  // nx·ny, if requested
};

struct GridPredictInfo {
  double cutoff = 0.0;          // τ: every dropped term k(x, x_i) ≤ ατ (0: none dropped)
  double variance_bound = 0.0;  // absolute bound on the σ² truncation error
  double feature_bound = 0.0;   // max over features of the f truncation bound
  double kept_fraction = 1.0;   // mean over tiles of |S| / N
  int tiles = 0;
};

// Calls `sink` once per tile, from `options.threads` workers at once (tiles
// are disjoint; the sink must only write its own cells).  The grid is the
// outer product of the axis coordinates xs (first latent axis) and ys.
// Throws Error for a model with q ≠ 2; an exception thrown by the sink is
// rethrown here after the workers stop.
using GridTileSink = std::function<void(const GridTile&)>;
GridPredictInfo predict_grid_tiles(const LatentGp& model, const Eigen::VectorXd& xs,
                                   const Eigen::VectorXd& ys, const GridPredictOptions& options,
                                   const GridTileSink& sink);

struct GridPrediction {
  Eigen::MatrixXd features;  // cells × D, cell (ix, iy) at row iy·xs.size() + ix
  Eigen::VectorXd variance;  // cells
  GridPredictInfo info;
};
GridPrediction predict_grid(const LatentGp& model, const Eigen::VectorXd& xs, const Eigen::VectorXd& ys,
                            const GridPredictOptions& options = {});

// h(x) = −D/2 ln σ²(x) − ½‖x‖² (method.md §3) at one point from its σ², as
// Sgplvm::height computes it.
double height_from_variance(const LatentGp& model, double x, double y, double variance);

// h(x) on the grid (cell (ix, iy) at iy·xs.size() + ix).
Eigen::VectorXd height_grid(const LatentGp& model, const Eigen::VectorXd& xs, const Eigen::VectorXd& ys,
                            int threads = 1);

}  // namespace posemap::gp
