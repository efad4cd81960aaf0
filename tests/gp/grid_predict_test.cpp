// Grid prediction (gp/grid_predict.h) against the direct per-point formula
// Sgplvm::predict on a model trained on a real clip, and variants of it with
// a long length scale (every point kept: the direct path) and a short one
// (strong truncation).
#include "gp/grid_predict.h"

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>

#include "base/error.h"
#include "gp/sgplvm.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "test_support.h"

namespace posemap::gp {
namespace {

using posemap::testing::mocap_dir;

// CMU 131_01 (start, walk, stop), every 6th frame (~166 rows), paper encoding.
const Sgplvm& trained() {
  static std::unique_ptr<Sgplvm> m = [] {
    motion::Clip clip = motion::read_bvh(mocap_dir() / "cmu_max" / "131_01.bvh");
    motion::DatasetOptions o;
    o.every = 6;
    motion::Dataset data = motion::build_dataset({clip}, o);
    motion::Encoding enc = motion::Encoding::fit(motion::EncodingKind::Paper, data);
    SgplvmOptions so;
    so.warn = [](const std::string&) {};
    auto g = std::make_unique<Sgplvm>(Sgplvm::initialise(enc.encode(data), so));
    TrainOptions t;
    t.optimizer_options.max_iterations = 60;
    g->train(t);
    return g;
  }();
  return *m;
}

// The same model with γ multiplied by `factor` (K and its caches rebuilt).
Sgplvm with_gamma(const Sgplvm& m, double factor) {
  return Sgplvm(m.mean(), m.centred_data(), m.latent(), std::log(m.alpha()), std::log(m.beta()),
                std::log(m.gamma() * factor), m.scales().array().log().matrix(), m.plain(),
                m.scale_mode(), m.active_columns());
}

// G points over the training box widened by 10% (so some cells lie off the data).
Eigen::VectorXd axis(const Sgplvm& m, int col, int G) {
  double lo = m.latent().col(col).minCoeff(), hi = m.latent().col(col).maxCoeff();
  double pad = 0.1 * (hi - lo);
  Eigen::VectorXd v(G);
  for (int a = 0; a < G; ++a) v(a) = lo - pad + (hi - lo + 2 * pad) * a / std::max(1, G - 1);
  return v;
}

Eigen::MatrixXd points(const Eigen::VectorXd& xs, const Eigen::VectorXd& ys) {
  Eigen::MatrixXd P(xs.size() * ys.size(), 2);
  for (Eigen::Index b = 0; b < ys.size(); ++b)
    for (Eigen::Index a = 0; a < xs.size(); ++a) P.row(b * xs.size() + a) << xs(a), ys(b);
  return P;
}

// σ² = k(x,x) − ‖L⁻¹k_x‖² in long double (Cholesky of K, no explicit
// inverse): the reference both the grid and the double-precision direct
// formula are measured against.
Eigen::VectorXd reference_variance(const Sgplvm& m, const Eigen::MatrixXd& P) {
  using MatL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::MatrixXd& X = m.latent();
  const long double alpha = m.alpha(), gamma = m.gamma(), noise = 1.0L / m.beta();
  auto k = [&](const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& b) {
    long double dx = static_cast<long double>(a(0)) - b(0), dy = static_cast<long double>(a(1)) - b(1);
    return alpha * std::exp(-0.5L * gamma * (dx * dx + dy * dy));
  };
  MatL K(X.rows(), X.rows());
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (Eigen::Index j = 0; j < X.rows(); ++j) K(i, j) = k(X.row(i), X.row(j)) + (i == j ? noise : 0.0L);
  Eigen::LLT<MatL> llt(K);
  MatL Ks(X.rows(), P.rows());
  for (Eigen::Index c = 0; c < P.rows(); ++c)
    for (Eigen::Index i = 0; i < X.rows(); ++i) Ks(i, c) = k(P.row(c), X.row(i));
  MatL V = llt.matrixL().solve(Ks);
  Eigen::VectorXd out(P.rows());
  for (Eigen::Index c = 0; c < P.rows(); ++c) out(c) = static_cast<double>(alpha + noise - V.col(c).squaredNorm());
  return out;
}

struct Errors {
  double f_abs = 0;        // grid f vs Sgplvm::predict (same K⁻¹Y)
  double var_rel = 0;      // grid σ² vs the long-double reference
  double direct_rel = 0;   // Sgplvm::predict's σ² vs the same reference, for scale
};

// f against Sgplvm::predict at every cell; σ² against the long-double
// reference at every `stride`-th cell (it is slow under the sanitizers).
Errors compare(const Sgplvm& m, const Eigen::VectorXd& xs, const Eigen::VectorXd& ys,
               const GridPrediction& p, int stride = 1) {
  Eigen::MatrixXd F;
  Eigen::VectorXd V;
  Eigen::MatrixXd P = points(xs, ys);
  m.predict(P, &F, &V);
  Errors e;
  e.f_abs = (p.features - F).cwiseAbs().maxCoeff();
  const Eigen::Index n = (P.rows() + stride - 1) / stride;
  Eigen::MatrixXd Ps(n, 2);
  Eigen::VectorXd grid(n), direct(n);
  for (Eigen::Index r = 0; r < n; ++r) {
    Ps.row(r) = P.row(r * stride);
    grid(r) = p.variance(r * stride);
    direct(r) = V(r * stride);
  }
  Eigen::VectorXd R = reference_variance(m, Ps);
  e.var_rel = ((grid - R).array().abs() / R.array()).maxCoeff();
  e.direct_rel = ((direct - R).array().abs() / R.array()).maxCoeff();
  return e;
}

TEST(GridPredict, MatchesDirectPredictionOnRealData) {
  POSEMAP_REQUIRE_MOCAP();
  const Sgplvm& base = trained();
  // γ × 1/30: every point kept (the direct formula); × 1: the trained model;
  // × 8: strongly local (most points dropped per tile).
  for (double factor : {1.0 / 30.0, 1.0, 8.0}) {
    Sgplvm m = with_gamma(base, factor);
    for (int G : {2, 7, 100}) {
      SCOPED_TRACE(::testing::Message() << "gamma x" << factor << ", G = " << G);
      Eigen::VectorXd xs = axis(m, 0, G), ys = axis(m, 1, G);
      GridPrediction p = predict_grid(m, xs, ys);
      ASSERT_EQ(p.features.rows(), G * G);
      ASSERT_EQ(p.variance.size(), G * G);
      Errors e = compare(m, xs, ys, p, G == 100 ? 7 : 1);
      std::printf("gamma x%.3g G=%d kept %.3f: max |df| %.3g, max |dvar|/var %.3g (direct formula %.3g)\n",
                  factor, G, p.info.kept_fraction, e.f_abs, e.var_rel, e.direct_rel);
      // Truncation is bounded by info (far below); the rest is rounding of
      // two differently ordered sums.
      EXPECT_LT(e.f_abs, 1e-9);
      EXPECT_LT(e.var_rel, 1e-9);
      EXPECT_LE(p.info.variance_bound, GridPredictOptions{}.tolerance / m.beta() * 1.0001);
      EXPECT_LT(p.info.feature_bound, 1e-10);
      if (factor < 1 || G < 7) {
        EXPECT_GT(p.info.kept_fraction, 0.3);
      }
      if (factor == 8.0 && G == 100) {
        EXPECT_LT(p.info.kept_fraction, 0.6);  // truncation really used
      }
    }
  }
}

TEST(GridPredict, KeepEverythingWhenToleranceIsZero) {
  POSEMAP_REQUIRE_MOCAP();
  Sgplvm m = with_gamma(trained(), 8.0);
  Eigen::VectorXd xs = axis(m, 0, 40), ys = axis(m, 1, 30);  // not square
  GridPredictOptions o;
  o.tolerance = 0;
  GridPrediction p = predict_grid(m, xs, ys, o);
  EXPECT_EQ(p.info.kept_fraction, 1.0);
  EXPECT_EQ(p.info.variance_bound, 0.0);
  Errors e = compare(m, xs, ys, p);
  EXPECT_LT(e.f_abs, 1e-9);
  EXPECT_LT(e.var_rel, 1e-9);
  // And the default truncation changes the answer by less than its bound
  // (plus rounding).
  GridPrediction q = predict_grid(m, xs, ys);
  EXPECT_LT(q.info.kept_fraction, 1.0);
  EXPECT_LT((q.variance - p.variance).cwiseAbs().maxCoeff(), q.info.variance_bound + 1e-12 * m.kernel().self());  // + rounding
  EXPECT_LT((q.features - p.features).cwiseAbs().maxCoeff(), q.info.feature_bound + 1e-11);
}

TEST(GridPredict, SameBitsForAnyThreadCountAndTileOrder) {
  POSEMAP_REQUIRE_MOCAP();
  const Sgplvm& m = trained();
  Eigen::VectorXd xs = axis(m, 0, 61), ys = axis(m, 1, 53);
  GridPredictOptions o;
  o.threads = 1;
  GridPrediction one = predict_grid(m, xs, ys, o);
  o.threads = 2;
  GridPrediction two = predict_grid(m, xs, ys, o);
  o.threads = 3;
  GridPrediction three = predict_grid(m, xs, ys, o);
  EXPECT_EQ(one.features, two.features);
  EXPECT_EQ(one.variance, two.variance);
  EXPECT_EQ(one.features, three.features);
  EXPECT_EQ(one.variance, three.variance);
}

TEST(GridPredict, HeightGridMatchesSgplvmHeight) {
  POSEMAP_REQUIRE_MOCAP();
  const Sgplvm& m = trained();
  Eigen::VectorXd xs = axis(m, 0, 37), ys = axis(m, 1, 41);
  Eigen::VectorXd h = height_grid(m, xs, ys, 2);
  Eigen::VectorXd direct = m.height(points(xs, ys));
  ASSERT_EQ(h.size(), direct.size());
  // |δh| ≤ D/2 · |δσ²|/σ².
  EXPECT_LT((h - direct).cwiseAbs().maxCoeff(), 1e-9 * m.modelled_features());
  // The height is highest near the data: the best cell is within a few
  // cells of a training point, the corners (off the data) are lower.
  Eigen::Index best;
  h.maxCoeff(&best);
  Eigen::Vector2d x(xs(best % xs.size()), ys(best / xs.size()));
  double nearest = (m.latent().rowwise() - x.transpose()).rowwise().norm().minCoeff();
  EXPECT_LT(nearest, 3 * (xs(1) - xs(0)) + 3 * (ys(1) - ys(0)));
}

TEST(GridPredict, FarFromTheDataIsThePrior) {
  POSEMAP_REQUIRE_MOCAP();
  const Sgplvm& m = trained();
  // A grid 100 length scales away from every training point: no point is
  // kept, f = μ and σ² = α + β⁻¹ exactly.
  double far = m.latent().cwiseAbs().maxCoeff() + 100.0 / std::sqrt(m.gamma());
  Eigen::VectorXd xs = Eigen::VectorXd::LinSpaced(9, far, far + 1), ys = Eigen::VectorXd::LinSpaced(5, far, far + 1);
  GridPrediction p = predict_grid(m, xs, ys);
  EXPECT_EQ(p.info.kept_fraction, 0.0);
  for (Eigen::Index c = 0; c < p.variance.size(); ++c) {
    EXPECT_EQ(p.variance(c), m.kernel().self());
    EXPECT_EQ(p.features.row(c), m.mean().transpose());
  }
}

TEST(GridPredict, ErrorsAndSinkExceptions) {
  POSEMAP_REQUIRE_MOCAP();
  const Sgplvm& m = trained();
  Eigen::VectorXd xs = axis(m, 0, 50), ys = axis(m, 1, 50);
  GridPredictOptions o;
  o.threads = 2;
  std::atomic<int> calls{0};
  EXPECT_THROW(predict_grid_tiles(m, xs, ys, o,
                                  [&](const GridTile&) {
                                    if (++calls >= 1) fail("stop here");
                                  }),
               Error);
  Eigen::VectorXd bad = xs;
  bad(3) = std::nan("");
  EXPECT_THROW(predict_grid(m, bad, ys), Error);
  // q = 3 is refused with a message.
  Eigen::MatrixXd X3(m.rows(), 3);
  X3 << m.latent(), Eigen::VectorXd::Zero(m.rows());
  Sgplvm m3(m.mean(), m.centred_data(), X3, std::log(m.alpha()), std::log(m.beta()),
            std::log(m.gamma()), m.scales().array().log().matrix(), m.plain(), m.scale_mode(),
            m.active_columns());
  try {
    predict_grid(m3, xs, ys);
    ADD_FAILURE() << "no error for q = 3";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("2-D latent space"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace posemap::gp
