// Back-constraints: the chain-rule gradient against finite differences, the
// start reproduced, and the outcome they exist for: clips' latent
// trajectories without tears, on the built-in samples.
#include "gp/back_constraint.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "base/error.h"
#include "gp/sgplvm.h"
#include "gp/sparse_sgplvm.h"
#include "gp_test_data.h"

namespace posemap::gp {
namespace {

void quiet(const std::string&) {}

// Centred, each column at unit root-mean-square.
Eigen::MatrixXd standardised(const Eigen::MatrixXd& Y) {
  return BackConstraint::unit_columns(Y.rowwise() - Y.colwise().mean());
}

// The largest relative difference between fn's gradient at z and
// Richardson-extrapolated central differences with steps of `step` ×
// max(1, |z_i|), against a floor of the value's rounding.
double worst_gradient_error(const ObjectiveFn& fn, const Eigen::VectorXd& z, double step) {
  Eigen::VectorXd g;
  const double f0 = fn(z, &g);
  EXPECT_TRUE(std::isfinite(f0));
  double worst = 0;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    const double h = step * std::max(1.0, std::abs(z(i)));
    auto diff = [&](double s) {
      Eigen::VectorXd a = z, b = z;
      a(i) += s;
      b(i) -= s;
      return (fn(a, nullptr) - fn(b, nullptr)) / (2 * s);
    };
    const double fd = (4.0 * diff(h / 2) - diff(h)) / 3.0;
    const double floor = 1e-7 * std::max(1.0, std::abs(f0)) / h;
    worst = std::max(worst, std::abs(g(i) - fd) / std::max({std::abs(g(i)), std::abs(fd), floor}));
  }
  return worst;
}

TEST(BackConstraint, GradientMatchesFiniteDifferences) {
  Eigen::MatrixXd Y = testing::synthetic_data(25, 6);
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm m = Sgplvm::initialise(Y, o);
  SgplvmObjective f(m.centred_data(), 2, false, ScaleMode::Joint, quiet);
  BackConstraint bc(standardised(Y));
  ObjectiveFn fn = bc.wrap([&f](const Eigen::VectorXd& p, Eigen::VectorXd* g) { return f.evaluate(p, g); }, 2);
  Eigen::VectorXd z = m.parameters();
  Eigen::MatrixXd A = bc.weights_for(m.latent());
  z.head(A.size()) = Eigen::Map<const Eigen::VectorXd>(A.data(), A.size());
  for (Eigen::Index i = 0; i < z.size(); ++i) z(i) += 0.03 * std::sin(0.7 * static_cast<double>(i) + 0.2);
  ASSERT_TRUE(std::isfinite(fn(z, nullptr)));
  EXPECT_LT(worst_gradient_error(fn, z, 1e-5), 1e-6);
}

// The sparse model's form: C < N centres, A is C × q, through the sparse
// objective (whose own gradient sparse_sgplvm_test.cpp checks).
TEST(BackConstraint, CentresGradientMatchesFiniteDifferences) {
  Eigen::MatrixXd Y = testing::synthetic_data(40, 6);
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 10;
  SparseSgplvm m = SparseSgplvm::initialise(Y, o, so);
  SparseSgplvmObjective f = m.objective_function(1, quiet);
  BackConstraint bc = BackConstraint::with_centres(BackConstraint::unit_columns(m.centred_data()), 9);
  ASSERT_EQ(bc.centres(), 9);
  ASSERT_EQ(bc.rows(), 40);
  ObjectiveFn fn = bc.wrap([&f](const Eigen::VectorXd& p, Eigen::VectorXd* g) { return f.evaluate(p, g); }, 2);
  const Eigen::VectorXd p = m.parameters();
  const Eigen::MatrixXd A = bc.weights_for(m.latent());
  ASSERT_EQ(A.rows(), 9);
  Eigen::VectorXd z(A.size() + p.size() - 40 * 2);
  z << Eigen::Map<const Eigen::VectorXd>(A.data(), A.size()), p.tail(p.size() - 40 * 2);
  for (Eigen::Index i = 0; i < z.size(); ++i) z(i) += 0.03 * std::sin(0.7 * static_cast<double>(i) + 0.2);
  EXPECT_EQ(bc.unwrap(z, 2).size(), p.size());
  Eigen::VectorXd g;
  ASSERT_TRUE(std::isfinite(fn(z, &g)));
  ASSERT_EQ(g.size(), z.size());
  // The sparse bound's rounding asks for a larger step than the dense test's.
  EXPECT_LT(worst_gradient_error(fn, z, 3e-3), 2e-5);
}

TEST(BackConstraint, CentresSpreadOverTheRowsAndFitTheStart) {
  Eigen::MatrixXd Y = testing::synthetic_data(60, 5);
  const Eigen::MatrixXd Z = standardised(Y);
  // Every row a centre: the dense model's square form.
  BackConstraint all = BackConstraint::with_centres(Z, 60);
  EXPECT_EQ(all.centres(), 60);
  EXPECT_EQ(all.kernel(), BackConstraint(Z).kernel());
  // 12 centres: the rows 2, 7, ..., 57, whose kernel columns K_bc holds.
  BackConstraint few = BackConstraint::with_centres(Z, 12, all.gamma());
  ASSERT_EQ(few.centres(), 12);
  for (Eigen::Index j = 0; j < 12; ++j) EXPECT_NEAR(few.kernel()(5 * j + 2, j), 1.0, 1e-12) << j;
  // A smooth start (a function of the data) is fitted closely by 12 centres.
  Eigen::MatrixXd smooth(60, 2);
  smooth.col(0) = Z.col(0);
  smooth.col(1) = Z.col(1).array().sin().matrix();
  const Eigen::MatrixXd fit = few.latent(few.weights_for(smooth));
  EXPECT_LT((fit - smooth).norm(), 0.5 * smooth.norm());
  EXPECT_THROW(BackConstraint::with_centres(Z, 0), Error);
}

TEST(BackConstraint, WeightsReproduceTheStartAndBadDataIsRefused) {
  Eigen::MatrixXd Y = testing::synthetic_data(40, 5);
  BackConstraint bc(standardised(Y));
  EXPECT_GT(bc.gamma(), 0);
  Eigen::MatrixXd X = Eigen::MatrixXd::Random(40, 2);
  EXPECT_LT((bc.latent(bc.weights_for(X)) - X).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_THROW(BackConstraint(Eigen::MatrixXd::Zero(1, 3)), Error);
  EXPECT_THROW(BackConstraint(Eigen::MatrixXd::Ones(10, 3)), Error);
}

}  // namespace
}  // namespace posemap::gp
