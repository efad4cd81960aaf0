// The inverse mapping of method.md §3 made to generalise (docs/model-format.md
// links here; the derivation is in docs/inverse-mapping.md):
//
//   x*(y) = argmin_x φ(x),  φ(x) = e(x) / (2 s²(x)) + D/2 ln s²(x) + ½‖x‖²,
//   e(x) = ‖W (y − f(x))‖²,  s²(x) = σ²(x) + σ₀²
//
// σ₀² is the noise floor: the GP's leave-one-out squared residual per
// feature, (1/(N D)) Σ_i Σ_k w_k² ([K⁻¹Y]_ik / [K⁻¹]_ii)² (Rasmussen and
// Williams 2006, eq. 5.12).  A model that reproduces its own frames almost
// exactly has σ²(x) ≈ β⁻¹ near the data, far below the residual of a pose it
// never saw; with σ² alone φ then prefers the empty latent space, where σ²
// grows to e/D, over the neighbourhood of similar frames.  The floor gives
// unseen poses the residual the model actually makes on a frame it did not
// train on.
//
// Starts: the latent points of the `starts` nearest training rows in the
// scaled feature space (W y), plus, for consecutive frames (`sequential`),
// the previous frame's answer.  The best φ of the optimised starts wins.
#pragma once

#include <Eigen/Core>

#include <functional>
#include <vector>

#include "gp/sgplvm.h"
#include "gp/sparse_sgplvm.h"

namespace posemap::gp {

struct ProjectOptions {
  int starts = 3;            // nearest training rows tried (≥ 1)
  bool noise_floor = true;   // σ₀² as above; false: the plain eq. of method.md §3
  bool sequential = false;   // rows are consecutive frames: warm-start from the previous row
  int threads = 1;           // worker threads (0: the hardware's); rows split into contiguous runs
  int max_iterations = 200;  // L-BFGS iterations per start
  // The sparse model: starts from the nearest of all N rows (a pass over
  // them per frame) rather than of the rows near the inducing inputs whose
  // predicted poses are nearest (below); for comparison (bench_project).
  bool exhaustive_starts = false;
  // Called on the calling thread with the number of rows done so far.
  std::function<void(long)> progress;
};

// One latent row per feature row (uncentred, M × D); throws Error on a
// non-finite feature or a width that is not the model's.
Eigen::MatrixXd project_features(const Sgplvm& model, const Eigen::MatrixXd& features,
                                 const ProjectOptions& options = {});

// The sparse model: φ on its predictive form, without a noise floor, from
// the `starts` nearest training rows among those near the inducing inputs
// whose f(z) is nearest to the pose (gp/projection.cpp, SparseStarts: per
// frame O(M·D + 512·D), not O(N·D)); no warm starts (options: starts,
// threads, max_iterations, exhaustive_starts and progress).  Each row is
// solved on its own: the same result for any thread count.
Eigen::MatrixXd project_features(const SparseSgplvm& model, const Eigen::MatrixXd& features,
                                 const ProjectOptions& options = {});

// Where the sparse model's starts come from (gp/projection.cpp): each
// training row in the cell of its nearest inducing input z, at most 128
// rows kept per cell as scaled feature columns, and W (f(z) − μ) per cell.
struct SparseStartIndex {
  Eigen::VectorXd w;            // the scales
  Eigen::MatrixXd fz;           // M × D: W (f(z_m) − μ)
  std::vector<int> first, rows; // cell m's kept rows: rows[first[m] .. first[m + 1])
  Eigen::MatrixXd ys;           // D × kept: W y_i of those rows, in the same order
  static SparseStartIndex build(const SparseSgplvm& model, int threads);
  // Positions (into rows and ys) of the kept rows of the 4 cells whose
  // f(z) is nearest to the centred pose yc in W y, more cells while they
  // hold fewer than `count`: O(M·D) whatever N.
  std::vector<int> near(const Eigen::RowVectorXd& yc, int count) const;
};

// Either model, by its kind.
Eigen::MatrixXd project_features(const LatentGp& model, const Eigen::MatrixXd& features,
                                 const ProjectOptions& options = {});

// φ(x) (above) for a GP given by its basis: the dense model's training
// points with P = K⁻¹ and C = K⁻¹Y, or the sparse model's inducing inputs
// with its predictive P and C; `floor` is σ₀² (0 for none).  Returns +inf
// where σ²(x) underflows; with `grad`, ∂φ/∂x too.
struct ProjectionBasis {
  const Eigen::MatrixXd& centres;  // rows: the points k(x, ·) is taken at
  const Eigen::MatrixXd& P;        // σ²(x) = k(x,x) − kᵀ P k
  const Eigen::MatrixXd& C;        // f(x) − μ = Cᵀ k
  RbfKernel kernel;
  int modelled_features;
  double floor = 0.0;
};
double projection_phi(const ProjectionBasis& basis, const Eigen::RowVectorXd& centred_pose, const Eigen::VectorXd& w2,
                      const Eigen::VectorXd& x, Eigen::VectorXd* grad);

// σ₀² (see above).
double projection_noise_floor(const Sgplvm& model);

// −φ(x) for the pose y (uncentred), for tests.
double projection_log_likelihood(const Sgplvm& model, const Eigen::RowVectorXd& y, const Eigen::RowVectorXd& x,
                                 bool noise_floor);

// φ and its gradient for one pose, for the finite-difference test.
ObjectiveFn projection_objective(const Sgplvm& model, const Eigen::RowVectorXd& y, bool noise_floor);

}  // namespace posemap::gp
