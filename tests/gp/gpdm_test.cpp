// GPDM dynamics (gp/gpdm.h, method.md §3.1): the gradient (M9) of every
// block against finite differences, alone, inside the dense objective and
// through back-constraints; the mean prediction (M10); the JSON round trip.
#include "gp/gpdm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "base/error.h"
#include "gp/back_constraint.h"
#include "gp/sgplvm.h"
#include "gp_test_data.h"

namespace posemap::gp {
namespace {

using posemap::testing::synthetic_data;

void quiet(const std::string&) {}

// Richardson-extrapolated central differences on every parameter; returns
// the worst relative error and its index.
std::pair<double, int> worst_gradient_error(const ObjectiveFn& f, const Eigen::VectorXd& p) {
  Eigen::VectorXd g;
  const double f0 = f(p, &g);
  EXPECT_TRUE(std::isfinite(f0));
  double worst = 0.0;
  int worst_i = -1;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double h = 1e-5 * std::max(1.0, std::abs(p(i)));
    auto diff = [&](double step) {
      Eigen::VectorXd a = p, b = p;
      a(i) += step;
      b(i) -= step;
      return (f(a, nullptr) - f(b, nullptr)) / (2 * step);
    };
    const double fd = (4.0 * diff(h / 2) - diff(h)) / 3.0;
    const double floor = 1e-7 * std::max(1.0, std::abs(f0)) / h;
    const double rel = std::abs(g(i) - fd) / std::max({std::abs(g(i)), std::abs(fd), floor});
    if (rel > worst) worst = rel, worst_i = static_cast<int>(i);
  }
  return {worst, worst_i};
}

// A wobbly trajectory per clip, q = 2.
Eigen::MatrixXd trajectories(int n) {
  Eigen::MatrixXd X(n, 2);
  for (int i = 0; i < n; ++i) {
    const double t = 0.4 * i;
    X(i, 0) = std::cos(t) + 0.05 * std::sin(7.1 * i);
    X(i, 1) = std::sin(t) + 0.05 * std::cos(5.3 * i);
  }
  return X;
}

TEST(GpdmGradient, EveryBlockBothOrders) {
  const int N = 24, q = 2;
  const Eigen::MatrixXd X = trajectories(N);
  Eigen::VectorXd lt(4);
  lt << 0.2, -0.3, -1.1, 2.5;
  for (int order : {1, 2}) {
    for (bool balanced : {false, true}) {
      // Three clips, one too short for any second-order transition.
      DynamicsOptions o{order, balanced, {10, 2, 12}};
      GpdmPrior prior(o, N, q, balanced ? 30.0 / q : 1.0);
      ObjectiveFn f = [&](const Eigen::VectorXd& p, Eigen::VectorXd* g) {
        Eigen::MatrixXd Xp = Eigen::Map<const Eigen::MatrixXd>(p.data(), N, q);
        Eigen::MatrixXd gX = Eigen::MatrixXd::Zero(N, q);
        Eigen::VectorXd gt;
        const double v = prior.evaluate(Xp, p.tail(4), g ? &gX : nullptr, g ? &gt : nullptr);
        if (g) {
          g->resize(p.size());
          g->head(N * q) = Eigen::Map<const Eigen::VectorXd>(gX.data(), N * q);
          g->tail(4) = gt;
        }
        return v;
      };
      Eigen::VectorXd p(N * q + 4);
      p << Eigen::Map<const Eigen::VectorXd>(X.data(), N * q), lt;
      auto [worst, at] = worst_gradient_error(f, p);
      EXPECT_LT(worst, 1e-6) << "order " << order << (balanced ? " balanced" : "") << ", worst at parameter "
                             << at << (at >= N * q ? " (ln theta)" : " (X)");
    }
  }
}

TEST(GpdmGradient, InsideTheDenseObjectiveAndThroughBackConstraints) {
  const Eigen::MatrixXd Y = synthetic_data(20, 5);
  for (int order : {1, 2}) {
    SgplvmOptions o;
    o.warn = quiet;
    o.dynamics = DynamicsOptions{order, true, {12, 8}};
    Sgplvm m = Sgplvm::initialise(Y, o);
    SgplvmObjective f = m.objective_function(quiet);
    ASSERT_TRUE(f.has_dynamics());
    Eigen::VectorXd p = m.parameters();
    ASSERT_EQ(p.size(), f.parameter_count());
    for (Eigen::Index i = 0; i < p.size(); ++i) p(i) += 0.05 * std::sin(1.3 * static_cast<double>(i) + 0.4);
    ObjectiveFn fn = [&f](const Eigen::VectorXd& x, Eigen::VectorXd* g) { return f.evaluate(x, g); };
    auto [worst, at] = worst_gradient_error(fn, p);
    EXPECT_LT(worst, 1e-6) << "order " << order << ", worst at parameter " << at;

    // X = K_bc A: the dynamics' ∂/∂X reaches A (back_constraint.h).
    Eigen::MatrixXd Z = m.centred_data();
    for (Eigen::Index k = 0; k < Z.cols(); ++k) Z.col(k) /= std::sqrt(Z.col(k).squaredNorm() / 20.0);
    BackConstraint bc(Z);
    ObjectiveFn wrapped = bc.wrap(fn, 2);
    Eigen::VectorXd z = m.parameters();
    Eigen::MatrixXd A = bc.weights_for(m.latent());
    z.head(40) = Eigen::Map<const Eigen::VectorXd>(A.data(), 40);
    for (Eigen::Index i = 0; i < z.size(); ++i) z(i) += 0.03 * std::sin(0.7 * static_cast<double>(i) + 0.2);
    auto [worst_bc, at_bc] = worst_gradient_error(wrapped, z);
    EXPECT_LT(worst_bc, 1e-6) << "back-constrained, order " << order << ", worst at parameter " << at_bc;
  }
}

TEST(GpdmObjective, AnUnfactorableDynamicsKernelGivesInfinityNotACrash) {
  // θ overflowing (or K_d not positive definite) leaves the dynamics'
  // gradient unwritten; the objective must say +inf before using it (a
  // 2-balanced training of the samples crashed there).
  const Eigen::MatrixXd Y = synthetic_data(20, 5);
  SgplvmOptions o;
  o.warn = quiet;
  o.dynamics = DynamicsOptions{2, true, {12, 8}};
  Sgplvm m = Sgplvm::initialise(Y, o);
  SgplvmObjective f = m.objective_function(quiet);
  Eigen::VectorXd p = m.parameters();
  p.tail(kDynamicsParameters).setConstant(800.0);  // e^800 overflows
  Eigen::VectorXd g = Eigen::VectorXd::Zero(p.size());
  EXPECT_EQ(f.evaluate(p, &g), std::numeric_limits<double>::infinity());
  EXPECT_EQ(f.evaluate(p, nullptr), std::numeric_limits<double>::infinity());
}

TEST(GpdmObjective, ReplacesTheUnitPriorByTheDynamicsTerm) {
  const Eigen::MatrixXd Y = synthetic_data(16, 4);
  SgplvmOptions o;
  o.warn = quiet;
  Sgplvm plain = Sgplvm::initialise(Y, o);
  o.dynamics = DynamicsOptions{1, false, {}};
  Sgplvm dyn = Sgplvm::initialise(Y, o);
  Eigen::VectorXd p = dyn.parameters();
  GpdmPrior prior(o.dynamics, 16, 2, 1.0);
  const double l_dyn = prior.evaluate(dyn.latent(), p.tail(4), nullptr, nullptr);
  EXPECT_NEAR(dyn.objective(), plain.objective() - 0.5 * dyn.latent().squaredNorm() + l_dyn,
              1e-9 * std::abs(plain.objective()));
}

TEST(GpdmDynamics, MeanPredictionFollowsTheTrainingTrajectory) {
  // A circle walked twice: the mean prediction from a training point is
  // close to the next training point, and a rollout keeps going round.
  const int N = 60;
  Eigen::MatrixXd X(N, 2);
  for (int i = 0; i < N; ++i) X.row(i) << std::cos(0.2 * i), std::sin(0.2 * i);
  Eigen::VectorXd lt(4);
  lt << 0.0, 0.0, -2.0, std::log(1e4);
  for (int order : {1, 2}) {
    GpdmDynamics d(order, false, {N}, lt, X);
    Eigen::RowVectorXd next = d.predict_next(X.middleRows(20 - order + 1, order));
    EXPECT_LT((next - X.row(21)).norm(), 0.02) << "order " << order;
    Eigen::MatrixXd roll = d.rollout(X.topRows(order), 40);
    ASSERT_EQ(roll.rows(), 40);
    // Each step turns about 0.2 rad at radius about 1.
    double angle = 0.0;
    for (int s = 1; s < 40; ++s) {
      const Eigen::RowVectorXd a = roll.row(s - 1), b = roll.row(s);
      angle += std::atan2(a(0) * b(1) - a(1) * b(0), a.dot(b));
      EXPECT_NEAR(b.norm(), 1.0, 0.1) << "order " << order << " step " << s;
    }
    EXPECT_NEAR(angle, 39 * 0.2, 0.4) << "order " << order;
  }
}

// A circle walked twice, and dynamics that have learnt it.
Eigen::MatrixXd circle(int n) {
  Eigen::MatrixXd X(n, 2);
  for (int i = 0; i < n; ++i) X.row(i) << std::cos(0.2 * i), std::sin(0.2 * i);
  return X;
}

Eigen::VectorXd circle_theta() {
  Eigen::VectorXd lt(4);
  lt << 0.0, 0.0, -2.0, std::log(1e4);
  return lt;
}

TEST(GpdmDynamics, PredictJacobianMatchesFiniteDifferences) {
  const Eigen::MatrixXd X = circle(60);
  for (int order : {1, 2}) {
    GpdmDynamics d(order, false, {60}, circle_theta(), X);
    // On the data and off it (inside the circle, where the linear term shows).
    for (const Eigen::MatrixXd& h : {Eigen::MatrixXd(X.middleRows(20, order)), Eigen::MatrixXd(0.3 * X.middleRows(7, order))}) {
      const Eigen::MatrixXd J = d.predict_jacobian(h);
      ASSERT_EQ(J.rows(), 2);
      ASSERT_EQ(J.cols(), 2 * order);
      for (int o = 0; o < order; ++o)
        for (int c = 0; c < 2; ++c) {
          const double step = 1e-6;
          Eigen::MatrixXd a = h, b = h;
          a(h.rows() - 1 - o, c) += step;  // z = [x_{t-1}, x_{t-2}]: the last row first
          b(h.rows() - 1 - o, c) -= step;
          const Eigen::RowVectorXd fd = (d.predict_next(a) - d.predict_next(b)) / (2 * step);
          for (int r = 0; r < 2; ++r)
            EXPECT_NEAR(J(r, o * 2 + c), fd(r), 1e-6 * std::max(1.0, std::abs(fd(r))))
                << "order " << order << " input " << o << " coordinate " << c;
        }
    }
  }
}

TEST(GpdmDynamics, BridgeFollowsTheCircleNotTheChord) {
  // From training point 10 to point 25 (3 rad round the circle) in 15 steps:
  // the chord cuts across at radius cos(1.5) = 0.07; the bridge goes round.
  const Eigen::MatrixXd X = circle(60);
  for (int order : {1, 2}) {
    GpdmDynamics d(order, false, {60}, circle_theta(), X);
    const Eigen::MatrixXd history = X.middleRows(11 - order, order);
    const Eigen::RowVectorXd end = X.row(25);
    Eigen::MatrixXd chord(14, 2);
    for (int t = 1; t < 15; ++t) chord.row(t - 1) = X.row(10) + (end - X.row(10)) * (t / 15.0);
    const DynamicsBridge b = bridge_dynamics(d, history, end, chord);
    ASSERT_EQ(b.points.rows(), 15);
    EXPECT_EQ(b.points.row(14), end);
    EXPECT_LT(b.energy, 0.01 * b.start_energy) << "order " << order;
    EXPECT_NEAR(b.energy, bridge_energy(d, history, b.points), 1e-12 * (1 + b.energy));
    for (int t = 0; t < 15; ++t) {
      EXPECT_NEAR(b.points.row(t).norm(), 1.0, 0.1) << "order " << order << " step " << t + 1;
      EXPECT_LT((b.points.row(t) - X.row(11 + t)).norm(), 0.1) << "order " << order << " step " << t + 1;
    }
    // A minimum: no coordinate moved either way lowers E.
    for (int t = 0; t < 14; ++t)
      for (int c = 0; c < 2; ++c)
        for (double step : {-1e-4, 1e-4}) {
          Eigen::MatrixXd p = b.points;
          p(t, c) += step;
          EXPECT_GE(bridge_energy(d, history, p), b.energy - 1e-12) << "order " << order << " step " << t + 1;
        }
  }
}

TEST(GpdmDynamics, BridgeRefusesBadShapes) {
  const Eigen::MatrixXd X = circle(30);
  GpdmDynamics d(2, false, {30}, circle_theta(), X);
  const Eigen::RowVectorXd end = X.row(5);
  EXPECT_THROW(bridge_dynamics(d, X.topRows(1), end, Eigen::MatrixXd::Zero(3, 2)), Error);  // history too short
  EXPECT_THROW(bridge_dynamics(d, X.topRows(2), end, Eigen::MatrixXd::Zero(3, 3)), Error);  // 3 coordinates
  EXPECT_THROW(bridge_energy(d, X.topRows(2), Eigen::MatrixXd::Zero(0, 2)), Error);        // no steps
  // One step: nothing to move, E is that of the end alone.
  const DynamicsBridge one = bridge_dynamics(d, X.topRows(2), end, Eigen::MatrixXd::Zero(0, 2));
  EXPECT_EQ(one.points.rows(), 1);
  EXPECT_DOUBLE_EQ(one.energy, (end - d.predict_next(X.topRows(2))).squaredNorm());
}

TEST(GpdmDynamics, JsonRoundTripAndBadFields) {
  const Eigen::MatrixXd Y = synthetic_data(18, 4);
  SgplvmOptions o;
  o.warn = quiet;
  o.dynamics = DynamicsOptions{2, true, {9, 9}};
  Sgplvm m = Sgplvm::initialise(Y, o);
  nlohmann::json j = m.to_json();
  ASSERT_TRUE(j.contains("dynamics"));
  Sgplvm back = Sgplvm::from_json(j);
  ASSERT_NE(back.dynamics(), nullptr);
  EXPECT_EQ(back.dynamics()->order(), 2);
  EXPECT_TRUE(back.dynamics()->balanced());
  EXPECT_EQ(back.dynamics()->clip_rows(), (std::vector<int>{9, 9}));
  EXPECT_EQ(back.objective(), m.objective());
  const Eigen::MatrixXd h = m.latent().topRows(2);
  EXPECT_EQ(back.dynamics()->predict_next(h), m.dynamics()->predict_next(h));
  // Without the field: no dynamics (every file before version 3).
  j.erase("dynamics");
  EXPECT_EQ(Sgplvm::from_json(j).dynamics(), nullptr);
  j["dynamics"] = {{"order", 3}, {"balanced", false}, {"log_theta", {0, 0, 0, 0}}, {"clip_rows", {18}}};
  EXPECT_THROW(Sgplvm::from_json(j), Error);
  j["dynamics"]["order"] = 1;
  j["dynamics"]["clip_rows"] = {10};
  try {
    Sgplvm::from_json(j);
    FAIL() << "clip rows that do not cover the model were accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dynamics"), std::string::npos) << e.what();
  }
}

TEST(GpdmOptions, ParseAndRefuse) {
  EXPECT_EQ(parse_dynamics("none").order, 0);
  EXPECT_EQ(parse_dynamics("1").order, 1);
  DynamicsOptions b = parse_dynamics("2-balanced");
  EXPECT_EQ(b.order, 2);
  EXPECT_TRUE(b.balanced);
  EXPECT_EQ(dynamics_name(2, true), "2-balanced");
  EXPECT_THROW(parse_dynamics("3"), Error);
  EXPECT_THROW(parse_dynamics("none-balanced"), Error);
  // No clip long enough for one transition.
  EXPECT_THROW(make_transitions({2, 2}, 4, 2), Error);
  EXPECT_THROW(make_transitions({5}, 6, 1), Error);
}

}  // namespace
}  // namespace posemap::gp
