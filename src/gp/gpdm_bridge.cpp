// A path of the dynamics between two latent points (gp/gpdm.h, method.md
// §6.7, M12): a nonlinear least-squares problem in the interior points,
// solved by Levenberg–Marquardt on its banded normal equations.
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <vector>

#include "base/error.h"
#include "gp/gpdm.h"

namespace posemap::gp {

namespace {

using Sparse = Eigen::SparseMatrix<double>;

// The residuals r_t = x_t − x̂_t (t = 1..T, stacked q at a time) of the
// points after `history`, and, when J is given, their Jacobian in the
// interior unknowns u = [x_1 .. x_{T−1}]:
//   ∂r_t/∂x_t = I,  ∂r_t/∂x_{t−1−o} = −(∂x̂_t/∂z)[:, o·q .. o·q + q)  (M11).
Eigen::VectorXd residuals(const GpdmDynamics& d, const Eigen::MatrixXd& history, const Eigen::MatrixXd& points,
                          Sparse* J) {
  const Eigen::Index q = points.cols(), T = points.rows(), H = history.rows();
  const int order = d.order();
  Eigen::MatrixXd all(H + T, q);
  all.topRows(H) = history;
  all.bottomRows(T) = points;
  Eigen::VectorXd r(T * q);
  std::vector<Eigen::Triplet<double>> trip;
  for (Eigen::Index t = 0; t < T; ++t) {
    const Eigen::Index at = H + t;
    const Eigen::MatrixXd before = all.middleRows(at - order, order);
    r.segment(t * q, q) = all.row(at) - d.predict_next(before);
    if (!J) continue;
    if (t < T - 1)
      for (Eigen::Index c = 0; c < q; ++c) trip.emplace_back(t * q + c, t * q + c, 1.0);
    const Eigen::MatrixXd Jt = d.predict_jacobian(before);
    for (int o = 0; o < order; ++o) {
      const Eigen::Index u = at - 1 - o - H;  // the unknown this input is, if any
      if (u < 0 || u >= T - 1) continue;
      for (Eigen::Index a = 0; a < q; ++a)
        for (Eigen::Index b = 0; b < q; ++b) trip.emplace_back(t * q + a, u * q + b, -Jt(a, o * q + b));
    }
  }
  if (J) {
    J->resize(T * q, (T - 1) * q);
    J->setFromTriplets(trip.begin(), trip.end());
  }
  return r;
}

void check_shapes(const GpdmDynamics& d, const Eigen::MatrixXd& history, Eigen::Index q, Eigen::Index steps) {
  if (history.rows() < d.order() || history.cols() != q)
    fail("dynamics path: the history needs the last {} points of {} coordinates", d.order(), q);
  if (steps < 1 || steps > 100000) fail("dynamics path: {} steps (expected 1 to 100000)", steps);
}

}  // namespace

double bridge_energy(const GpdmDynamics& d, const Eigen::MatrixXd& history, const Eigen::MatrixXd& points) {
  check_shapes(d, history, points.cols(), points.rows());
  return residuals(d, history, points, nullptr).squaredNorm();
}

DynamicsBridge bridge_dynamics(const GpdmDynamics& d, const Eigen::MatrixXd& history, const Eigen::RowVectorXd& end,
                               const Eigen::MatrixXd& init, int max_iterations) {
  const Eigen::Index q = end.size(), T = init.rows() + 1;
  check_shapes(d, history, q, T);
  if (init.rows() > 0 && init.cols() != q) fail("dynamics path: the start has {} coordinates, expected {}", init.cols(), q);
  DynamicsBridge b;
  b.points.resize(T, q);
  if (T > 1) b.points.topRows(T - 1) = init;
  b.points.row(T - 1) = end;
  Sparse J;
  Eigen::VectorXd r = residuals(d, history, b.points, T > 1 ? &J : nullptr);
  b.energy = b.start_energy = r.squaredNorm();
  if (T == 1) return b;
  Eigen::SimplicialLDLT<Sparse> solver;
  double lambda = -1;  // set from the first normal matrix's diagonal
  for (b.iterations = 0; b.iterations < max_iterations; ++b.iterations) {
    const Sparse A0 = Sparse(J.transpose()) * J;
    const Eigen::VectorXd g = J.transpose() * r;
    if (lambda < 0) lambda = 1e-3 * std::max(A0.diagonal().maxCoeff(), 1e-12);
    bool accepted = false;
    while (!accepted && lambda < 1e12) {
      Sparse A = A0;
      for (Eigen::Index i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += lambda;
      solver.compute(A);
      if (solver.info() != Eigen::Success) {
        lambda *= 4;
        continue;
      }
      const Eigen::VectorXd step = solver.solve(-g);
      Eigen::MatrixXd trial = b.points;
      for (Eigen::Index t = 0; t + 1 < T; ++t) trial.row(t) += step.segment(t * q, q).transpose();
      Sparse Jn;
      const Eigen::VectorXd rn = residuals(d, history, trial, &Jn);
      const double En = rn.squaredNorm();
      if (std::isfinite(En) && En < b.energy) {
        const double gain = b.energy - En;
        b.points = std::move(trial);
        r = rn;
        J = std::move(Jn);
        b.energy = En;
        lambda = std::max(lambda / 3, 1e-12);
        accepted = true;
        if (gain <= 1e-10 * (1 + En)) return b;
      } else {
        lambda *= 4;
      }
    }
    if (!accepted) break;  // no step lowers E: a minimum to working precision
  }
  return b;
}

}  // namespace posemap::gp
