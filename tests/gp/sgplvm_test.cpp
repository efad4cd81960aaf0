#include "gp/sgplvm.h"

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include <cmath>

#include "base/error.h"
#include "gp/kernel.h"
#include "gp_test_data.h"
#include "test_support.h"

namespace posemap::gp {
namespace {

using posemap::testing::bench_dir;
using posemap::testing::read_matrix_file;
using posemap::testing::synthetic_data;

void quiet(const std::string&) {}

// Central differences on every parameter of each block; relative error
// |g − fd| / max(|g|, |fd|, floor) where the floor ignores entries whose size
// is at the level of rounding error in f.
void check_gradient(SgplvmObjective& f, const Eigen::VectorXd& p, double tolerance) {
  Eigen::VectorXd g;
  double f0 = f.evaluate(p, &g);
  ASSERT_TRUE(std::isfinite(f0));
  const int n = static_cast<int>(p.size());
  const int N = f.rows(), q = f.latent_dim();
  double worst = 0.0;
  int worst_i = -1;
  for (int i = 0; i < n; ++i) {
    double h = 1e-5 * std::max(1.0, std::abs(p(i)));
    // Richardson-extrapolated central differences (error O(h⁴)).
    auto diff = [&](double step) {
      Eigen::VectorXd a = p, b = p;
      a(i) += step;
      b(i) -= step;
      return (f.evaluate(a, nullptr) - f.evaluate(b, nullptr)) / (2 * step);
    };
    double fd = (4.0 * diff(h / 2) - diff(h)) / 3.0;
    double floor = 1e-7 * std::max(1.0, std::abs(f0)) / h;  // rounding level of fd
    double rel = std::abs(g(i) - fd) / std::max({std::abs(g(i)), std::abs(fd), floor});
    if (rel > worst) worst = rel, worst_i = i;
  }
  std::string block = worst_i < N * q        ? "X"
                      : worst_i == N * q     ? "ln alpha"
                      : worst_i == N * q + 1 ? "ln beta"
                      : worst_i == N * q + 2 ? "ln gamma"
                                             : "ln w";
  EXPECT_LT(worst, tolerance) << "worst at parameter " << worst_i << " (" << block << ")";
}

Eigen::VectorXd perturbed(const Sgplvm& m) {
  // Away from the PCA start so that no gradient block is special.
  Eigen::VectorXd p = m.parameters();
  for (Eigen::Index i = 0; i < p.size(); ++i) p(i) += 0.05 * std::sin(1.3 * static_cast<double>(i) + 0.4);
  return p;
}

Eigen::MatrixXd centred(const Eigen::MatrixXd& Y) { return Y.rowwise() - Y.colwise().mean(); }

TEST(SgplvmGradient, SyntheticEveryBlock) {
  Eigen::MatrixXd Y = synthetic_data(25, 6);
  for (bool plain : {false, true}) {
    for (ScaleMode mode : {ScaleMode::Joint, ScaleMode::Profile}) {
      SgplvmOptions o;
      o.plain = plain;
      o.scales = mode;
      o.latent_dim = 3;
      o.warn = quiet;
      Sgplvm m = Sgplvm::initialise(Y, o);
      SgplvmObjective f(m.centred_data(), 3, plain, mode, quiet);
      SCOPED_TRACE(plain ? "plain" : (mode == ScaleMode::Joint ? "joint" : "profile"));
      check_gradient(f, perturbed(m), 1e-6);
    }
  }
}

TEST(SgplvmGradient, RealDataPaper114) {
  POSEMAP_REQUIRE_BENCH();
  Eigen::MatrixXd Y = read_matrix_file(bench_dir() / "paper114.txt");
  if (Y.size() == 0) GTEST_SKIP() << "paper114.txt absent";
  for (bool plain : {false, true}) {
    SgplvmOptions o;
    o.plain = plain;
    o.warn = quiet;
    Sgplvm m = Sgplvm::initialise(Y, o);
    SgplvmObjective f(m.centred_data(), 2, plain, ScaleMode::Joint, quiet);
    SCOPED_TRACE(plain ? "plain" : "scaled");
    check_gradient(f, perturbed(m), 1e-6);
  }
}

TEST(SgplvmObjective, MatchesDirectFormula) {
  Eigen::MatrixXd Y = centred(synthetic_data(15, 4));
  Eigen::MatrixXd X = Y.leftCols(2) * 0.3;
  RbfKernel k{1.3, 20.0, 0.7};
  Eigen::VectorXd lw(4);
  lw << 0.1, -0.2, 0.3, 0.0;
  Eigen::MatrixXd K = rbf_train(k, X);
  Eigen::MatrixXd Yw = Y * lw.array().exp().matrix().asDiagonal();
  Eigen::LLT<Eigen::MatrixXd> llt(K);
  double logdet = 2 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
  double E = 2.0 * logdet + 0.5 * (Yw.transpose() * llt.solve(Yw)).trace() + 0.5 * X.squaredNorm();
  double L = E + std::log(1.3 * 20.0 * 0.7) - 15.0 * lw.sum();
  SgplvmObjective f(Y, 2, false, ScaleMode::Joint, quiet);
  Eigen::VectorXd p(15 * 2 + 3 + 4);
  p << Eigen::Map<const Eigen::VectorXd>(X.data(), 30), std::log(1.3), std::log(20.0), std::log(0.7), lw;
  EXPECT_NEAR(f.evaluate(p, nullptr), L, 1e-10 * std::abs(L));
  EXPECT_NEAR(f.last_peer_objective(), E, 1e-10 * std::abs(E));
}

TEST(SgplvmInit, PcaHasUnitVariancePerLatentColumn) {
  Eigen::MatrixXd Y = synthetic_data(40, 7);
  for (int q : {1, 2, 4}) {
    SgplvmOptions o;
    o.latent_dim = q;
    o.warn = quiet;
    Sgplvm m = Sgplvm::initialise(Y, o);
    ASSERT_EQ(m.latent().cols(), q);
    for (int c = 0; c < q; ++c) {
      EXPECT_NEAR(m.latent().col(c).mean(), 0.0, 1e-12);
      EXPECT_NEAR(m.latent().col(c).squaredNorm() / 40.0, 1.0, 1e-10);
    }
  }
}

TEST(SgplvmTrain, LowersObjectiveOnSyntheticData) {
  Eigen::MatrixXd Y = synthetic_data(30, 5);
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm m = Sgplvm::initialise(Y, o);
  double before = m.objective();
  TrainOptions t;
  t.optimizer_options.max_iterations = 200;
  TrainReport r = m.train(t);
  EXPECT_LT(r.objective, before - 10.0);
  EXPECT_DOUBLE_EQ(r.objective, m.objective());
  // The trained model reconstructs its training rows closely.
  Eigen::MatrixXd F;
  Eigen::VectorXd v;
  m.predict(m.latent(), &F, &v);
  double rel = (F - Y).norm() / (Y.rowwise() - Y.colwise().mean()).norm();
  EXPECT_LT(rel, 0.2);
  EXPECT_TRUE((v.array() > 0).all());
}

TEST(SgplvmTrain, Paper114ReachesPeerObjective) {
  POSEMAP_REQUIRE_BENCH();
  Eigen::MatrixXd Y = read_matrix_file(bench_dir() / "paper114.txt");
  if (Y.size() == 0) GTEST_SKIP() << "paper114.txt absent";
  // The peers' setting: plain GPLVM, PCA start, α = 1, γ = 1, β⁻¹ = e⁻², 1000 iterations.
  SgplvmOptions o;
  o.plain = true;
  o.warn = quiet;
  for (OptimizerKind kind : {OptimizerKind::Scg, OptimizerKind::Lbfgs}) {
    Sgplvm m = Sgplvm::initialise(Y, o);
    double before = m.objective();
    TrainOptions t;
    t.optimizer = kind;
    t.optimizer_options.max_iterations = 1000;
    TrainReport r = m.train(t);
    EXPECT_LT(r.objective, before);
    EXPECT_DOUBLE_EQ(r.objective, r.peer_objective);  // plain mode: L_GP is E
    if (kind == OptimizerKind::Lbfgs) {
      // The better peer (GPy, L-BFGS-B) reached E = −11426.2 on this matrix.
      EXPECT_LT(r.peer_objective, -11426.2);
    } else {
      // GPc's SCG stopped at −11290.9, GPy's SCG reached −11376.8.
      EXPECT_LT(r.peer_objective, -11350.0);
    }
  }
}

TEST(SgplvmTrain, ScaledModelOnPaper114) {
  POSEMAP_REQUIRE_BENCH();
  Eigen::MatrixXd Y = read_matrix_file(bench_dir() / "paper114.txt");
  if (Y.size() == 0) GTEST_SKIP() << "paper114.txt absent";
  for (ScaleMode mode : {ScaleMode::Joint, ScaleMode::Profile}) {
    SgplvmOptions o;
    o.scales = mode;
    o.warn = quiet;
    Sgplvm m = Sgplvm::initialise(Y, o);
    double before = m.objective();
    TrainOptions t;
    t.optimizer_options.max_iterations = 300;
    TrainReport r = m.train(t);
    EXPECT_LT(r.objective, before - 1000.0);
    EXPECT_TRUE(m.latent().allFinite());
    // At the optimum the scales satisfy their closed form w_k² = N / Y_kᵀK⁻¹Y_k
    // (exactly in Profile mode, approximately after joint optimisation).
    Eigen::MatrixXd K = rbf_train(m.kernel(), m.latent());
    Eigen::LLT<Eigen::MatrixXd> llt(K);
    Eigen::VectorXd c = (m.centred_data().cwiseProduct(llt.solve(m.centred_data()))).colwise().sum();
    Eigen::VectorXd w2 = m.scales().array().square();
    double worst = ((w2.array() * c.array() / 114.0) - 1.0).abs().maxCoeff();
    EXPECT_LT(worst, mode == ScaleMode::Profile ? 1e-8 : 0.3);
  }
}

TEST(SgplvmTrain, DeterministicBitForBit) {
  Eigen::MatrixXd Y = synthetic_data(30, 5);
  auto run = [&] {
    SgplvmOptions o;
    o.warn = quiet;
    Sgplvm m = Sgplvm::initialise(Y, o);
    TrainOptions t;
    t.optimizer_options.max_iterations = 60;
    m.train(t);
    return m.to_json().dump();
  };
  EXPECT_EQ(run(), run());
}

TEST(SgplvmJson, RoundTripIsBitExact) {
  Eigen::MatrixXd Y = synthetic_data(20, 4);
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm m = Sgplvm::initialise(Y, o);
  TrainOptions t;
  t.optimizer_options.max_iterations = 30;
  m.train(t);
  Sgplvm back = Sgplvm::from_json(nlohmann::json::parse(m.to_json().dump()));
  EXPECT_EQ(back.latent(), m.latent());
  EXPECT_EQ(back.centred_data(), m.centred_data());
  EXPECT_EQ(back.mean(), m.mean());
  EXPECT_EQ(back.scales(), m.scales());
  EXPECT_EQ(back.alpha(), m.alpha());
  EXPECT_EQ(back.beta(), m.beta());
  EXPECT_EQ(back.gamma(), m.gamma());
  Eigen::MatrixXd at = m.latent().topRows(3);
  EXPECT_EQ(back.height(at), m.height(at));
}

TEST(SgplvmJson, BadFieldsNameTheField) {
  Eigen::MatrixXd Y = synthetic_data(10, 3);
  SgplvmOptions o;
  o.warn = quiet;
  nlohmann::json j = Sgplvm::initialise(Y, o).to_json();
  nlohmann::json a = j;
  a.erase("log_beta");
  EXPECT_THROW(
      {
        try {
          Sgplvm::from_json(a);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("log_beta"), std::string::npos);
          throw;
        }
      },
      Error);
  nlohmann::json b = j;
  b["latent"][3] = nlohmann::json::array({1.0});
  EXPECT_THROW(Sgplvm::from_json(b), Error);
  nlohmann::json c = j;
  c["rows"] = "ten";
  EXPECT_THROW(Sgplvm::from_json(c), Error);
}

TEST(SgplvmDegenerate, ClearErrorsOrWorkingModels) {
  SgplvmOptions o;
  o.warn = quiet;
  // One row.
  EXPECT_THROW(Sgplvm::initialise(Eigen::MatrixXd::Ones(1, 4), o), Error);
  // All columns constant.
  EXPECT_THROW(Sgplvm::initialise(Eigen::MatrixXd::Constant(10, 4, 3.0), o), Error);
  // One constant column: left out of the scaled model (with a warning), kept
  // in the plain one; both train.
  Eigen::MatrixXd Y = synthetic_data(12, 4);
  Y.col(2).setConstant(5.0);
  int warnings = 0;
  SgplvmOptions counting = o;
  counting.warn = [&](const std::string&) { ++warnings; };
  Sgplvm sm = Sgplvm::initialise(Y, counting);
  EXPECT_EQ(warnings, 1);
  EXPECT_EQ(sm.active_columns(), (std::vector<int>{0, 1, 3}));
  TrainOptions t0;
  t0.optimizer_options.max_iterations = 20;
  EXPECT_TRUE(std::isfinite(sm.train(t0).objective));
  Eigen::MatrixXd F;
  sm.predict(sm.latent(), &F, nullptr);
  EXPECT_NEAR((F.col(2).array() - 5.0).abs().maxCoeff(), 0.0, 1e-9);
  Sgplvm sback = Sgplvm::from_json(sm.to_json());
  EXPECT_EQ(sback.active_columns(), sm.active_columns());
  EXPECT_EQ(sback.objective(), sm.objective());
  SgplvmOptions plain = o;
  plain.plain = true;
  Sgplvm pm = Sgplvm::initialise(Y, plain);
  TrainOptions t;
  t.optimizer_options.max_iterations = 20;
  EXPECT_TRUE(std::isfinite(pm.train(t).objective));
  // NaN in the data.
  Eigen::MatrixXd bad = synthetic_data(10, 3);
  bad(4, 1) = std::nan("");
  EXPECT_THROW(Sgplvm::initialise(bad, o), Error);
  // q < 1.
  SgplvmOptions q0 = o;
  q0.latent_dim = 0;
  EXPECT_THROW(Sgplvm::initialise(synthetic_data(10, 3), q0), Error);
}

TEST(SgplvmDegenerate, DuplicateRowsAndFewRowsTrain) {
  SgplvmOptions o;
  int warnings = 0;
  o.warn = [&](const std::string&) { ++warnings; };
  // Every row twice.
  Eigen::MatrixXd base = synthetic_data(10, 4);
  Eigen::MatrixXd Y(20, 4);
  Y << base, base;
  Sgplvm m = Sgplvm::initialise(Y, o);
  TrainOptions t;
  t.optimizer_options.max_iterations = 50;
  TrainReport r = m.train(t);
  EXPECT_TRUE(std::isfinite(r.objective));
  EXPECT_TRUE(m.latent().allFinite());
  // N < q: 3 rows, q = 4: the unused latent dimensions start (and stay) at zero.
  SgplvmOptions big = o;
  big.latent_dim = 4;
  Sgplvm small = Sgplvm::initialise(synthetic_data(3, 5), big);
  EXPECT_GT(warnings, 0);
  TrainReport rs = small.train(t);
  EXPECT_TRUE(std::isfinite(rs.objective));
  EXPECT_TRUE(small.latent().allFinite());
  Eigen::VectorXd h = small.height(small.latent());
  EXPECT_TRUE(h.allFinite());
}

TEST(SgplvmJitter, NonPositiveDefiniteKernelGetsJitter) {
  // Two identical latent points and no noise to speak of: K is singular.
  Eigen::MatrixXd Y = centred(synthetic_data(6, 3));
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(6, 2);
  X.col(0) << 0, 0, 1, 2, 3, 4;
  int warnings = 0;
  SgplvmObjective f(Y, 2, true, ScaleMode::Joint, [&](const std::string&) { ++warnings; });
  Eigen::VectorXd p(6 * 2 + 3);
  p << Eigen::Map<const Eigen::VectorXd>(X.data(), 12), 0.0, std::log(1e30), 0.0;
  Eigen::VectorXd g;
  double v = f.evaluate(p, &g);
  EXPECT_TRUE(std::isfinite(v));
  EXPECT_TRUE(g.allFinite());
  EXPECT_GT(f.last_jitter(), 0.0);
  EXPECT_EQ(warnings, 1);
  // Overflowing parameters give +inf, not NaN.
  p(12) = 1000.0;
  EXPECT_EQ(f.evaluate(p, &g), std::numeric_limits<double>::infinity());
}

TEST(SgplvmPredict, VarianceAndHeight) {
  Eigen::MatrixXd Y = synthetic_data(25, 4);
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm m = Sgplvm::initialise(Y, o);
  TrainOptions t;
  t.optimizer_options.max_iterations = 100;
  m.train(t);
  Eigen::MatrixXd far(1, 2);
  far << 50.0, 50.0;
  Eigen::VectorXd v_far, v_near;
  m.predict(far, nullptr, &v_far);
  m.predict(m.latent().topRows(1), nullptr, &v_near);
  // Far from the data σ² is the prior variance α + β⁻¹; at a training point less.
  EXPECT_NEAR(v_far(0), m.alpha() + 1.0 / m.beta(), 1e-12);
  EXPECT_LT(v_near(0), v_far(0));
  EXPECT_GT(v_near(0), 1.0 / m.beta() * (1 - 1e-9));
  Eigen::VectorXd h = m.height(m.latent().topRows(1));
  EXPECT_NEAR(h(0), -2.0 * std::log(v_near(0)) - 0.5 * m.latent().row(0).squaredNorm(), 1e-9);
  // Wrong latent dimension.
  EXPECT_THROW(m.predict(Eigen::MatrixXd::Zero(1, 3), nullptr, &v_far), Error);
}

TEST(SgplvmProject, RecoversTrainingPoints) {
  Eigen::MatrixXd Y = synthetic_data(30, 5);
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm m = Sgplvm::initialise(Y, o);
  TrainOptions t;
  t.optimizer_options.max_iterations = 200;
  m.train(t);
  Eigen::MatrixXd P = m.project(Y);
  ASSERT_EQ(P.rows(), 30);
  Eigen::MatrixXd F;
  m.predict(P, &F, nullptr);
  for (int i = 0; i < 30; ++i) {
    // The projection scores at least as well as the training point itself.
    EXPECT_GE(m.projection_score(Y.row(i), P.row(i)),
              m.projection_score(Y.row(i), m.latent().row(i)) - 1e-6);
  }
  double rel = (F - Y).norm() / (Y.rowwise() - Y.colwise().mean()).norm();
  EXPECT_LT(rel, 0.2);
}

}  // namespace
}  // namespace posemap::gp
