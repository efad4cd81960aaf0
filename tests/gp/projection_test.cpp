// The inverse mapping (gp/projection.h): its gradient, the noise floor, and
// that threads and warm starts change nothing but the time.
#include "gp/projection.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>

#include "base/error.h"
#include "gp_test_data.h"

namespace posemap::gp {
namespace {

using testing::synthetic_data;

void quiet(const std::string&) {}

Sgplvm trained(int n, int d, int iterations) {
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm m = Sgplvm::initialise(synthetic_data(n, d), o);
  TrainOptions t;
  t.optimizer_options.max_iterations = iterations;
  m.train(t);
  return m;
}

TEST(Projection, GradientMatchesFiniteDifferencesWithAndWithoutTheFloor) {
  Sgplvm m = trained(40, 6, 60);
  // A pose the model did not see: between two training rows, perturbed.
  Eigen::RowVectorXd y = 0.5 * (synthetic_data(40, 6).row(10) + synthetic_data(40, 6).row(11));
  y(2) += 0.1;
  for (bool floor : {false, true}) {
    ObjectiveFn f = projection_objective(m, y, floor);
    for (int at : {3, 10, 25}) {
      Eigen::VectorXd x = m.latent().row(at).transpose() + Eigen::Vector2d(0.13, -0.07);
      Eigen::VectorXd g;
      f(x, &g);
      for (int k = 0; k < 2; ++k) {
        const double h = 1e-6;
        Eigen::VectorXd a = x, b = x;
        a(k) += h;
        b(k) -= h;
        double fd = (f(a, nullptr) - f(b, nullptr)) / (2 * h);
        EXPECT_NEAR(g(k), fd, 1e-5 * std::max(1.0, std::abs(fd))) << "floor " << floor << " row " << at << " k " << k;
      }
    }
  }
}

TEST(Projection, TheNoiseFloorIsTheLeaveOneOutResidual) {
  Sgplvm m = trained(30, 5, 100);
  // Brute force: refit nothing, predict row i from the others with the same
  // hyperparameters and latent points (the closed form is exact for that).
  const Eigen::MatrixXd& X = m.latent();
  const Eigen::MatrixXd& Y = m.centred_data();
  const RbfKernel k = m.kernel();
  const Eigen::VectorXd w2 = m.scales().array().square();
  double sum = 0;
  for (int i = 0; i < m.rows(); ++i) {
    std::vector<int> rest;
    for (int j = 0; j < m.rows(); ++j)
      if (j != i) rest.push_back(j);
    const int n = m.rows() - 1;
    Eigen::MatrixXd K(n, n), Yr(n, Y.cols());
    Eigen::VectorXd kx(n);
    for (int a = 0; a < n; ++a) {
      Yr.row(a) = Y.row(rest[static_cast<size_t>(a)]);
      kx(a) = k.alpha * std::exp(-0.5 * k.gamma * (X.row(rest[static_cast<size_t>(a)]) - X.row(i)).squaredNorm());
      for (int b = 0; b < n; ++b)
        K(a, b) = k.alpha * std::exp(-0.5 * k.gamma *
                                     (X.row(rest[static_cast<size_t>(a)]) - X.row(rest[static_cast<size_t>(b)])).squaredNorm());
      K(a, a) += 1.0 / m.beta();
    }
    Eigen::RowVectorXd f = (K.ldlt().solve(kx)).transpose() * Yr;
    sum += ((Y.row(i) - f).array().square() * w2.transpose().array()).sum();
  }
  double brute = sum / (m.rows() * static_cast<double>(m.modelled_features()));
  EXPECT_NEAR(projection_noise_floor(m), brute, 1e-6 * brute);
  EXPECT_GT(projection_noise_floor(m), 0.0);
}

TEST(Projection, ThreadsAndWarmStartsGiveAtLeastAsGoodPoints) {
  Sgplvm m = trained(60, 5, 100);
  Eigen::MatrixXd Y = synthetic_data(60, 5);
  // Unseen poses: midpoints of consecutive training rows.
  Eigen::MatrixXd Q = 0.5 * (Y.topRows(59) + Y.bottomRows(59));
  ProjectOptions one;
  Eigen::MatrixXd P1 = project_features(m, Q, one);
  ProjectOptions many;
  many.threads = 3;
  many.sequential = true;
  long last = 0;
  many.progress = [&](long done) {
    EXPECT_GE(done, last);
    last = done;
  };
  Eigen::MatrixXd P3 = project_features(m, Q, many);
  EXPECT_EQ(last, 59);
  // The guard: no answer reconstructs worse than the nearest training row's point.
  const Eigen::VectorXd w2 = m.scales().array().square();
  auto residual = [&](const Eigen::RowVectorXd& y, const Eigen::RowVectorXd& x) {
    Eigen::MatrixXd F;
    m.predict(x, &F, nullptr);
    return ((F.row(0) - y).array().square() * w2.transpose().array()).sum();
  };
  double sum1 = 0, sum3 = 0, sum_nn = 0;
  for (int i = 0; i < Q.rows(); ++i) {
    Eigen::Index nn = 0;
    ((Y.rowwise() - Q.row(i)).array().square().rowwise() * w2.transpose().array()).rowwise().sum().minCoeff(&nn);
    const double e_nn = residual(Q.row(i), m.latent().row(nn));
    EXPECT_LE(residual(Q.row(i), P1.row(i)), e_nn * (1 + 1e-9)) << "row " << i;
    EXPECT_LE(residual(Q.row(i), P3.row(i)), e_nn * (1 + 1e-9)) << "row " << i;
    sum1 += residual(Q.row(i), P1.row(i));
    sum3 += residual(Q.row(i), P3.row(i));
    sum_nn += e_nn;
  }
  EXPECT_LT(sum1, 0.9 * sum_nn);  // and between training rows it does better
  EXPECT_LT(sum3, 0.9 * sum_nn);
  Eigen::MatrixXd bad = Q;
  bad(3, 1) = std::nan("");
  EXPECT_THROW(project_features(m, bad, many), Error);
}

}  // namespace
}  // namespace posemap::gp
