// The inverse mapping (gp/projection.h): its gradient, the noise floor, and
// that threads and warm starts change nothing but the time; the sparse
// model's starts from the inducing inputs' cells find points as good as the
// starts from all rows, and its threads give the serial answer to the bit.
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

SparseSgplvm trained_sparse(const Eigen::MatrixXd& Y, int inducing) {
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = inducing;
  SparseSgplvm m = SparseSgplvm::initialise(Y, o, so);
  TrainOptions t;
  t.optimizer_options.max_iterations = 40;
  m.train(t);
  return m;
}

TEST(SparseProjection, ThreadsGiveTheSerialAnswerAndCellsMatchAllRows) {
  // More rows than a cell keeps (kPerCell = 128) in some cells: 3000 rows, 5 inducing inputs.
  const Eigen::MatrixXd Y = synthetic_data(3000, 6);
  const SparseSgplvm m = trained_sparse(Y, 5);
  // Unseen poses: midpoints of rows three apart.
  Eigen::MatrixXd Q(200, Y.cols());
  for (int i = 0; i < Q.rows(); ++i) Q.row(i) = 0.5 * (Y.row(14 * i) + Y.row(14 * i + 3));
  ProjectOptions serial;
  serial.threads = 1;
  const Eigen::MatrixXd P1 = project_features(m, Q, serial);
  for (int threads : {2, 3, 0}) {
    ProjectOptions o;
    o.threads = threads;
    long last = 0;
    o.progress = [&](long done) {
      EXPECT_GE(done, last);
      last = done;
    };
    EXPECT_TRUE(project_features(m, Q, o) == P1) << threads << " threads";
    EXPECT_EQ(last, Q.rows());
  }
  // Against the starts from the nearest of all rows: φ as low (to 1e-6) on
  // nearly every pose, and the reconstructions as close overall.
  ProjectOptions all = serial;
  all.exhaustive_starts = true;
  const Eigen::MatrixXd Pa = project_features(m, Q, all);
  const GridBasis g = m.grid_basis();
  const ProjectionBasis basis{*g.points, *g.quad, *g.weights, m.kernel(), m.modelled_features(), 0.0};
  const Eigen::VectorXd w2 = m.scales().array().square();
  int as_low = 0;
  double e1 = 0, ea = 0;
  Eigen::MatrixXd F1, Fa;
  m.predict(P1, &F1, nullptr);
  m.predict(Pa, &Fa, nullptr);
  for (int i = 0; i < Q.rows(); ++i) {
    const Eigen::RowVectorXd yc = Q.row(i) - m.mean().transpose();
    const double p1 = projection_phi(basis, yc, w2, P1.row(i).transpose(), nullptr);
    const double pa = projection_phi(basis, yc, w2, Pa.row(i).transpose(), nullptr);
    if (p1 <= pa + 1e-6 * std::max(1.0, std::abs(pa))) ++as_low;
    e1 += ((F1.row(i) - Q.row(i)).array().square() * w2.transpose().array()).sum();
    ea += ((Fa.row(i) - Q.row(i)).array().square() * w2.transpose().array()).sum();
  }
  EXPECT_GE(as_low, 190) << "of " << Q.rows();
  EXPECT_LE(e1, 1.1 * ea);
  // A training pose comes back near its own point's reconstruction.
  const Eigen::MatrixXd P0 = project_features(m, Y.topRows(20), serial);
  Eigen::MatrixXd F0, Ft;
  m.predict(P0, &F0, nullptr);
  m.predict(m.latent().topRows(20), &Ft, nullptr);
  for (int i = 0; i < 20; ++i) {
    const double own = ((Ft.row(i) - Y.row(i)).array().square() * w2.transpose().array()).sum();
    const double got = ((F0.row(i) - Y.row(i)).array().square() * w2.transpose().array()).sum();
    EXPECT_LE(got, own * (1 + 1e-6) + 1e-9) << "row " << i;
  }
  Eigen::MatrixXd bad = Q;
  bad(3, 1) = std::nan("");
  EXPECT_THROW(project_features(m, bad, serial), Error);
}

}  // namespace
}  // namespace posemap::gp
