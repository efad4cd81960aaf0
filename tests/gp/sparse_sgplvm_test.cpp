// The sparse Scaled GPLVM (gp/sparse_sgplvm.h): gradients against finite
// differences, the objective and prediction equal to the dense model's with
// Z = X (M = N, no jitter), bit-identical results for any thread count, the
// model file, the grid prediction and training on real data.
#include "gp/sparse_sgplvm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "base/error.h"
#include "gp/grid_predict.h"
#include "gp/sgplvm.h"
#include "gp/train_estimate.h"
#include "gp_test_data.h"
#include "test_support.h"

namespace posemap::gp {
namespace {

using posemap::testing::bench_dir;
using posemap::testing::read_matrix_file;
using posemap::testing::synthetic_data;

void quiet(const std::string&) {}

Eigen::VectorXd perturbed(Eigen::VectorXd p) {
  for (Eigen::Index i = 0; i < p.size(); ++i) p(i) += 0.05 * std::sin(1.3 * static_cast<double>(i) + 0.4);
  return p;
}

// Richardson-extrapolated central differences on every parameter, with a
// step of `step` × max(1, |p_i|).  The step is larger than the dense test's:
// the bound's value carries rounding of order ε_mach · cond(K_uu) · βD·N
// (tr(K_uu⁻¹Ψ) against Nα; cond(K_uu) up to M/ε), which smaller steps
// would amplify.
void check_gradient(SparseSgplvmObjective& f, const Eigen::VectorXd& p, double tolerance, double step = 1e-2) {
  Eigen::VectorXd g;
  double f0 = f.evaluate(p, &g);
  ASSERT_TRUE(std::isfinite(f0));
  const int N = f.rows(), M = f.inducing(), q = f.latent_dim();
  double worst = 0.0;
  Eigen::Index worst_i = -1;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    double h = step * std::max(1.0, std::abs(p(i)));
    auto diff = [&](double step) {
      Eigen::VectorXd a = p, b = p;
      a(i) += step;
      b(i) -= step;
      return (f.evaluate(a, nullptr) - f.evaluate(b, nullptr)) / (2 * step);
    };
    double fd = (4.0 * diff(h / 2) - diff(h)) / 3.0;
    double floor = 1e-7 * std::max(1.0, std::abs(f0)) / h;
    double rel = std::abs(g(i) - fd) / std::max({std::abs(g(i)), std::abs(fd), floor});
    if (rel > worst) worst = rel, worst_i = i;
  }
  const Eigen::Index o = static_cast<Eigen::Index>(N + M) * q;
  std::string block = worst_i < N * q ? "X" : worst_i < o ? "Z" : worst_i == o ? "ln alpha"
                      : worst_i == o + 1 ? "ln beta" : worst_i == o + 2 ? "ln gamma" : "ln w";
  EXPECT_LT(worst, tolerance) << "worst at parameter " << worst_i << " (" << block << ")";
}

TEST(SparseGradient, SyntheticEveryBlock) {
  Eigen::MatrixXd Y = synthetic_data(40, 6);
  for (bool plain : {false, true}) {
    for (ScaleMode mode : {ScaleMode::Joint, ScaleMode::Profile}) {
      SgplvmOptions o;
      o.plain = plain;
      o.scales = mode;
      o.warn = quiet;
      SparseOptions so;
      so.inducing = 12;
      SparseSgplvm m = SparseSgplvm::initialise(Y, o, so);
      SparseSgplvmObjective f = m.objective_function(1, quiet);
      SCOPED_TRACE(plain ? "plain" : (mode == ScaleMode::Joint ? "joint" : "profile"));
      check_gradient(f, perturbed(m.parameters()), 2e-5, 3e-3);
    }
  }
}

TEST(SparseGradient, RealDataPaper114) {
  POSEMAP_REQUIRE_BENCH();
  Eigen::MatrixXd Y = read_matrix_file(bench_dir() / "paper114.txt");
  if (Y.size() == 0) GTEST_SKIP() << "paper114.txt absent";
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 12;
  // The default inducing jitter (10⁻⁶) is enough here (this test once
  // used 10⁻⁴): the differences are clean, and a 1 % error in ∂L/∂Z fails it.
  SparseSgplvm m = SparseSgplvm::initialise(Y, o, so);
  SparseSgplvmObjective f = m.objective_function(1, quiet);
  check_gradient(f, perturbed(m.parameters()), 5e-4, 3e-3);
}

// The bound's rounding on a trained model of real data with the default ε:
// the data term β‖y‖² − β²φᵀS⁻¹φ cancels to a few parts in 10⁴ there, so
// φᵀS⁻¹φ must come from triangular solves (a sum of squares), not from an
// explicit S⁻¹ (whose rounding made L-BFGS stop after 182 of 1000 iterations
// at N = 20,000: method.md §3.2).  Here the solves leave ~0.008 on |f| ≈
// 7e5, the explicit inverse ~9.
TEST(SparseObjective, RoundingFarBelowASmallStepOnATrainedModel) {
  POSEMAP_REQUIRE_BENCH();
  Eigen::MatrixXd Y = read_matrix_file(bench_dir() / "large3459.txt");
  if (Y.size() == 0) GTEST_SKIP() << "large3459.txt absent";
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 100;
  SparseSgplvm m = SparseSgplvm::initialise(Y, o, so);
  TrainOptions t;
  t.threads = 2;
  t.optimizer = OptimizerKind::Lbfgs;
  t.optimizer_options.max_iterations = 150;
  m.train(t);
  SparseSgplvmObjective f = m.objective_function(2, quiet);
  Eigen::VectorXd p = m.parameters(), g;
  const double f0 = f.evaluate(p, &g);
  const Eigen::VectorXd d = -g.normalized();
  // Steps of 1e-9 to 1e-7 along −g: the first-order change is −a‖g‖; what is
  // left is rounding (the second-order term is ≲ a²‖∇²f‖, far smaller here).
  double worst = 0.0;
  for (double a : {1e-9, 3e-9, 1e-8, 3e-8, 1e-7}) {
    const double change = f.evaluate(p + a * d, nullptr) - f0;
    worst = std::max(worst, std::abs(change + a * g.norm()));
  }
  RecordProperty("rounding", std::to_string(worst));
  EXPECT_LT(worst, 1e-7 * std::abs(f0)) << "f = " << f0 << ", |g| = " << g.norm();
}

// With Z = X, M = N and ε = 0, Q = K_ff: the bound is the dense objective,
// and the gradient on X plus that on Z is the dense gradient on X.
TEST(SparseObjective, EqualsDenseWithInducingAtData) {
  Eigen::MatrixXd Y = synthetic_data(16, 5);
  for (bool plain : {false, true}) {
    for (ScaleMode mode : {ScaleMode::Joint, ScaleMode::Profile}) {
      SCOPED_TRACE(plain ? "plain" : (mode == ScaleMode::Joint ? "joint" : "profile"));
      SgplvmOptions o;
      o.plain = plain;
      o.scales = mode;
      o.warn = quiet;
      o.init_gamma = 3.0;  // K_ff well conditioned, so K_uu = K_ff needs no jitter
      Sgplvm dense = Sgplvm::initialise(Y, o);
      SgplvmObjective fd = dense.objective_function(quiet);
      Eigen::VectorXd pd = dense.parameters();
      const Eigen::Index N = dense.rows(), q = dense.latent_dim();
      // Sparse parameters: X, Z = X, then the rest as the dense ones.
      Eigen::VectorXd ps(pd.size() + N * q);
      ps << pd.head(N * q), pd.head(N * q), pd.tail(pd.size() - N * q);
      SparseSgplvmObjective fs(dense.centred_data(), static_cast<int>(q), static_cast<int>(N), plain, mode, 0.0, 1,
                               quiet);
      Eigen::VectorXd gd, gs;
      double vd = fd.evaluate(pd, &gd), vs = fs.evaluate(ps, &gs);
      ASSERT_TRUE(std::isfinite(vd));
      EXPECT_NEAR(vs, vd, 1e-9 * std::abs(vd));
      EXPECT_NEAR(fs.last_peer_objective(), fd.last_peer_objective(), 1e-9 * std::abs(vd));
      Eigen::VectorXd gx = gs.head(N * q) + gs.segment(N * q, N * q);
      EXPECT_LT((gx - gd.head(N * q)).cwiseAbs().maxCoeff(), 1e-7 * std::max(1.0, gd.cwiseAbs().maxCoeff()));
      Eigen::VectorXd rest_d = gd.tail(gd.size() - N * q), rest_s = gs.tail(gs.size() - 2 * N * q);
      EXPECT_LT((rest_s - rest_d).cwiseAbs().maxCoeff(), 1e-7 * std::max(1.0, rest_d.cwiseAbs().maxCoeff()));
    }
  }
}

TEST(SparsePredict, EqualsDenseWithInducingAtData) {
  Eigen::MatrixXd Y = synthetic_data(16, 5);
  SgplvmOptions o;
  o.warn = quiet;
  o.init_gamma = 3.0;
  Sgplvm dense = Sgplvm::initialise(Y, o);
  SparseSgplvm sparse(dense.mean(), dense.centred_data(), dense.latent(), dense.latent(), std::log(dense.alpha()),
                      std::log(dense.beta()), std::log(dense.gamma()), dense.scales().array().log().matrix(),
                      dense.plain(), dense.scale_mode(), dense.active_columns(), 0.0);
  Eigen::MatrixXd Xs(4, 2);
  Xs << 0.1, 0.2, -1.0, 0.5, 2.0, -1.5, 0.0, 0.0;
  Eigen::MatrixXd Fd, Fs;
  Eigen::VectorXd vd, vs;
  dense.predict(Xs, &Fd, &vd);
  sparse.predict(Xs, &Fs, &vs);
  EXPECT_LT((Fd - Fs).cwiseAbs().maxCoeff(), 1e-6 * Fd.cwiseAbs().maxCoeff());
  EXPECT_LT((vd - vs).cwiseAbs().maxCoeff(), 1e-6 * vd.maxCoeff());
}

TEST(SparseObjective, SameBitsForAnyThreadCount) {
  Eigen::MatrixXd Y = synthetic_data(700, 6);  // 3 chunks of 256 rows
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 25;
  SparseSgplvm m = SparseSgplvm::initialise(Y, o, so);
  SparseSgplvmObjective f = m.objective_function(1, quiet);
  ASSERT_GT(m.rows(), f.chunk_rows());
  Eigen::VectorXd p = perturbed(m.parameters()), g1, g2;
  double v1 = f.evaluate(p, &g1);
  f.set_threads(2);
  double v2 = f.evaluate(p, &g2);
  EXPECT_EQ(v1, v2);
  EXPECT_TRUE(g1 == g2);
}

TEST(SparseModel, TrainsAndSavesExactly) {
  Eigen::MatrixXd Y = synthetic_data(120, 6);
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 15;
  SparseSgplvm m = SparseSgplvm::initialise(Y, o, so);
  TrainOptions t;
  t.optimizer_options.max_iterations = 40;
  TrainReport r = m.train(t);
  EXPECT_LT(r.objective, r.initial_objective - 1.0);
  EXPECT_NEAR(m.objective(), r.objective, 1e-9 * std::abs(r.objective));

  // The GP's own JSON, through text, restores it exactly (full precision).
  std::shared_ptr<const LatentGp> read = gp_from_json(nlohmann::json::parse(m.to_json().dump()));
  ASSERT_EQ(read->kind(), gp::ModelKind::Sparse);
  const LatentGp& back = *read;
  const auto& s = dynamic_cast<const SparseSgplvm&>(back);
  EXPECT_TRUE(s.inducing_inputs() == m.inducing_inputs());
  EXPECT_TRUE(s.latent() == m.latent());
  EXPECT_EQ(s.jitter(), m.jitter());
  Eigen::MatrixXd X = m.latent().topRows(10), F1, F2;
  Eigen::VectorXd v1, v2;
  m.predict(X, &F1, &v1);
  back.predict(X, &F2, &v2);
  EXPECT_TRUE(F1 == F2);
  EXPECT_TRUE(v1 == v2);
  // The training points are reconstructed well (the model fits its data).
  double err = (F1 - Y.topRows(10)).norm();
  double spread = (Y.topRows(10).rowwise() - Y.colwise().mean()).norm();
  EXPECT_LT(err, 0.5 * spread);
}

TEST(SparseModel, GridPredictionMatchesDirect) {
  Eigen::MatrixXd Y = synthetic_data(150, 5);
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 20;
  SparseSgplvm m = SparseSgplvm::initialise(Y, o, so);
  TrainOptions t;
  t.optimizer_options.max_iterations = 30;
  m.train(t);
  Eigen::VectorXd xs = Eigen::VectorXd::LinSpaced(23, m.latent().col(0).minCoeff() - 0.3,
                                                  m.latent().col(0).maxCoeff() + 0.3);
  Eigen::VectorXd ys = Eigen::VectorXd::LinSpaced(17, m.latent().col(1).minCoeff() - 0.3,
                                                  m.latent().col(1).maxCoeff() + 0.3);
  GridPredictOptions go;
  go.threads = 2;
  GridPrediction g = predict_grid(m, xs, ys, go);
  Eigen::MatrixXd P(xs.size() * ys.size(), 2);
  for (Eigen::Index c = 0; c < P.rows(); ++c) P.row(c) << xs(c % xs.size()), ys(c / xs.size());
  Eigen::MatrixXd F;
  Eigen::VectorXd v;
  m.predict(P, &F, &v);
  EXPECT_LT((g.features - F).cwiseAbs().maxCoeff(), 1e-8 * std::max(1.0, F.cwiseAbs().maxCoeff()));
  EXPECT_LT(((g.variance - v).array() / v.array()).abs().maxCoeff(), 1e-7);
}

TEST(SparseModel, FileErrorsNameTheField) {
  Eigen::MatrixXd Y = synthetic_data(40, 4);
  SgplvmOptions o;
  o.warn = quiet;
  SparseOptions so;
  so.inducing = 8;
  nlohmann::json j = SparseSgplvm::initialise(Y, o, so).to_json();
  j["inducing"][3] = {1.0};
  try {
    (void)gp_from_json(j);
    FAIL() << "accepted a short inducing row";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'inducing' row 3"), std::string::npos) << e.what();
  }
  j["kind"] = "bogus";
  EXPECT_THROW((void)gp_from_json(j), Error);
}

// A dense model whose N × N matrices cannot fit is refused before anything
// is allocated, with the figure and the sparse option; the sparse model of
// the same rows fits.
TEST(TrainEstimate, RefusesADenseModelThatWouldNotFit) {
  const std::uint64_t eight_gib = 8ull << 30;
  TrainEstimate dense = estimate_training(ModelKind::Dense, 100000, 76, 2, 200, 1000);
  EXPECT_GT(dense.bytes, 9.0 * 8 * 1e10);  // nine N × N matrices at the peak
  try {
    check_fits(dense, eight_gib, 2);
    FAIL() << "a 100,000-row dense model was accepted in 8 GiB";
  } catch (const Error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("--model sparse"), std::string::npos) << m;
    EXPECT_NE(m.find("--every"), std::string::npos) << m;
  }
  TrainEstimate sparse = estimate_training(ModelKind::Sparse, 100000, 76, 2, 200, 1000);
  EXPECT_LT(sparse.bytes, 2.0 * (1ull << 30));
  // Back-constraints add their N × M kernel (and its start-up copies) only.
  TrainEstimate sparse_bc = estimate_training(ModelKind::Sparse, 100000, 76, 2, 200, 1000, 0, true);
  EXPECT_NEAR(sparse_bc.bytes - sparse.bytes, 8.0 * (3.0 * 100000 * 200 + 100000 * 76), 1.0);
  EXPECT_LT(sparse_bc.bytes, 2.0 * (1ull << 30));
  EXPECT_NO_THROW(check_fits(sparse, eight_gib, 2));
  EXPECT_EQ(resolve_model_kind({ModelKind::Auto, 200}, kSparseAboveRows), ModelKind::Dense);
  EXPECT_EQ(resolve_model_kind({ModelKind::Auto, 200}, kSparseAboveRows + 1), ModelKind::Sparse);
  // Dynamics (dense_terms) keep auto dense; an explicit choice stands.
  EXPECT_EQ(resolve_model_kind({ModelKind::Auto, 200}, kSparseAboveRows + 1, true), ModelKind::Dense);
  EXPECT_EQ(resolve_model_kind({ModelKind::Sparse, 200}, 10, true), ModelKind::Sparse);
  EXPECT_NE(describe(sparse).find("sparse GP (M = 200)"), std::string::npos);
}

}  // namespace
}  // namespace posemap::gp
