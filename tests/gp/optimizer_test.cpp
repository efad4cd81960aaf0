#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>

#include "gp/lbfgs.h"
#include "gp/scg.h"

namespace posemap::gp {
namespace {

// f(x) = ½ xᵀAx − bᵀx with A symmetric positive definite (condition ~100).
struct Quadratic {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  explicit Quadratic(int n) : A(n, n), b(n) {
    for (int i = 0; i < n; ++i) {
      b(i) = std::sin(1.7 * i + 0.3);
      for (int j = 0; j < n; ++j) A(i, j) = 0.1 * std::cos(0.9 * i * j);
    }
    A = A * A.transpose();
    for (int i = 0; i < n; ++i) A(i, i) += 1.0 + 99.0 * i / (n - 1);
  }
  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd* g) const {
    if (g) *g = A * x - b;
    return 0.5 * x.dot(A * x) - b.dot(x);
  }
  Eigen::VectorXd solution() const { return A.ldlt().solve(b); }
};

double rosenbrock(const Eigen::VectorXd& x, Eigen::VectorXd* g) {
  double f = 0;
  if (g) g->setZero(x.size());
  for (Eigen::Index i = 0; i + 1 < x.size(); ++i) {
    double a = x(i + 1) - x(i) * x(i), b = 1 - x(i);
    f += 100 * a * a + b * b;
    if (g) {
      (*g)(i) += -400 * a * x(i) - 2 * b;
      (*g)(i + 1) += 200 * a;
    }
  }
  return f;
}

TEST(Scg, QuadraticConvergesInAtMostNSteps) {
  const int n = 12;
  Quadratic q(n);
  OptimizerOptions o;
  o.max_iterations = n;
  o.x_tolerance = 0;
  o.f_tolerance = 0;
  // With the scale at its floor SCG is exact conjugate gradients.
  ScgOptions exact;
  exact.initial_scale = 1e-15;
  OptimizerResult r = scg(q, Eigen::VectorXd::Zero(n), o, exact);
  EXPECT_LE(r.iterations, n);
  EXPECT_LT((r.x - q.solution()).norm(), 1e-8 * q.solution().norm());
  // Netlab's start (β = 1) shrinks the scale as the model proves good.
  o.max_iterations = 4 * n;
  r = scg(q, Eigen::VectorXd::Zero(n), o);
  EXPECT_LT((r.x - q.solution()).norm(), 1e-6 * q.solution().norm());
}

TEST(Scg, Rosenbrock) {
  OptimizerOptions o;
  o.max_iterations = 5000;
  Eigen::VectorXd x0(2);
  x0 << -1.2, 1.0;
  OptimizerResult r = scg(rosenbrock, x0, o);
  EXPECT_LT((r.x - Eigen::Vector2d(1, 1)).norm(), 1e-4);
  EXPECT_LT(r.objective, 1e-8);
  // Higher dimension.
  Eigen::VectorXd x1 = Eigen::VectorXd::Constant(6, -0.5);
  r = scg(rosenbrock, x1, o);
  EXPECT_LT((r.x - Eigen::VectorXd::Ones(6)).norm(), 1e-4);
}

TEST(Lbfgs, Quadratic) {
  const int n = 12;
  Quadratic q(n);
  OptimizerOptions o;
  o.max_iterations = 100;
  OptimizerResult r = lbfgs(q, Eigen::VectorXd::Zero(n), o);
  EXPECT_LT((r.x - q.solution()).norm(), 1e-6 * q.solution().norm());
  EXPECT_LT(r.iterations, 60);
}

TEST(Lbfgs, Rosenbrock) {
  OptimizerOptions o;
  o.max_iterations = 1000;
  Eigen::VectorXd x0(2);
  x0 << -1.2, 1.0;
  OptimizerResult r = lbfgs(rosenbrock, x0, o);
  EXPECT_LT((r.x - Eigen::Vector2d(1, 1)).norm(), 1e-5);
  EXPECT_LT(r.iterations, 200);
  Eigen::VectorXd x1 = Eigen::VectorXd::Constant(6, -0.5);
  r = lbfgs(rosenbrock, x1, o);
  EXPECT_LT((r.x - Eigen::VectorXd::Ones(6)).norm(), 1e-5);
}

TEST(Optimizers, CallbackSeesEveryIterationAndCanStop) {
  for (int which = 0; which < 2; ++which) {
    std::atomic<bool> stop{false};
    int calls = 0;
    double last = std::numeric_limits<double>::infinity();
    bool monotone = true;
    OptimizerOptions o;
    o.max_iterations = 1000;
    o.stop = &stop;
    o.callback = [&](const IterationInfo& info) {
      ++calls;
      EXPECT_EQ(info.iteration, calls);
      if (info.objective > last) monotone = false;
      last = info.objective;
      if (calls == 7) stop = true;  // as the SIGINT handler does
      return true;
    };
    Eigen::VectorXd x0(2);
    x0 << -1.2, 1.0;
    OptimizerResult r = which == 0 ? scg(rosenbrock, x0, o) : lbfgs(rosenbrock, x0, o);
    EXPECT_EQ(r.reason, StopReason::Stopped);
    EXPECT_EQ(r.iterations, 7);
    EXPECT_EQ(calls, 7);
    EXPECT_TRUE(monotone);
    EXPECT_DOUBLE_EQ(r.objective, rosenbrock(r.x, nullptr));  // the result is the best point
  }
}

TEST(Optimizers, BackOffWhereTheObjectiveIsInfinite) {
  // f = x² − ln(1 − x) on x < 1, +inf beyond: the minimum is at x ≈ 0.366.
  auto f = [](const Eigen::VectorXd& x, Eigen::VectorXd* g) -> double {
    if (x(0) >= 1) return std::numeric_limits<double>::infinity();
    if (g) (*g)(0) = 2 * x(0) + 1 / (1 - x(0));
    return x(0) * x(0) - std::log(1 - x(0));
  };
  Eigen::VectorXd x0 = Eigen::VectorXd::Constant(1, -3.0);
  // f' = 0: 2x(1 − x) + 1 = 0, i.e. 2x² − 2x − 1 = 0; the root below 1.
  double expect = (2 - std::sqrt(4 + 8.0)) / 4;
  EXPECT_NEAR(scg(f, x0).x(0), expect, 1e-6);
  EXPECT_NEAR(lbfgs(f, x0).x(0), expect, 1e-6);
}

}  // namespace
}  // namespace posemap::gp
