#include "gp/lbfgs.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>


namespace posemap::gp {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Trial {
  double a = 0.0, f = kInf, d = 0.0;  // step, φ(a), φ'(a)
  Eigen::VectorXd g;
};

// Minimiser of the cubic through (a, fa, da) and (b, fb, db), safeguarded to
// the inner 80% of the interval; bisection when the cubic has no minimum.
double cubic_step(const Trial& lo, const Trial& hi) {
  double a = lo.a, b = hi.a;
  double lo_bound = std::min(a, b) + 0.1 * std::abs(b - a);
  double hi_bound = std::max(a, b) - 0.1 * std::abs(b - a);
  double mid = 0.5 * (a + b);
  if (!std::isfinite(hi.f) || !std::isfinite(lo.f)) return mid;
  double d1 = lo.d + hi.d - 3.0 * (lo.f - hi.f) / (a - b);
  double disc = d1 * d1 - lo.d * hi.d;
  if (!(disc >= 0)) return mid;
  double d2 = (b > a ? 1.0 : -1.0) * std::sqrt(disc);
  double denom = hi.d - lo.d + 2.0 * d2;
  if (denom == 0.0) return mid;
  double t = b - (b - a) * (hi.d + d2 - d1) / denom;
  if (!std::isfinite(t)) return mid;
  return std::clamp(t, lo_bound, hi_bound);
}

}  // namespace

namespace {

// The L-BFGS memory: the last `memory` pairs s = Δx, y = Δg with sᵀy > 0.
class History {
 public:
  explicit History(int memory) : memory_(memory) {}
  bool empty() const { return S_.empty(); }
  void clear() { S_.clear(), Y_.clear(), rho_.clear(); }
  void push(const Eigen::VectorXd& s, const Eigen::VectorXd& y) {
    const double sy = s.dot(y);
    if (!(sy > 1e-12 * s.norm() * y.norm())) return;  // curvature too weak to keep
    S_.push_back(s);
    Y_.push_back(y);
    rho_.push_back(1.0 / sy);
    if (static_cast<int>(S_.size()) > memory_) S_.pop_front(), Y_.pop_front(), rho_.pop_front();
  }
  // Two-loop recursion: d = −H g with H₀ = (sᵀy / yᵀy) I; a0 the first
  // trial step (length ≤ 1 without history).  Not a descent direction: the
  // history is forgotten and d = −g.  Returns gᵀd.
  double direction(const Eigen::VectorXd& g, Eigen::VectorXd& d, double& a0) {
    d = -g;
    std::vector<double> alpha(S_.size());
    for (std::size_t i = S_.size(); i-- > 0;) {
      alpha[i] = rho_[i] * S_[i].dot(d);
      d -= alpha[i] * Y_[i];
    }
    a0 = 1.0;
    if (!S_.empty()) {
      d *= S_.back().dot(Y_.back()) / Y_.back().squaredNorm();
    } else {
      a0 = 1.0 / std::max(1.0, g.norm());
    }
    for (std::size_t i = 0; i < S_.size(); ++i) {
      double b = rho_[i] * Y_[i].dot(d);
      d += (alpha[i] - b) * S_[i];
    }
    double dphi0 = g.dot(d);
    if (!(dphi0 < 0)) {
      clear();
      d = -g;
      dphi0 = g.dot(d);
      a0 = 1.0 / std::max(1.0, g.norm());
    }
    return dphi0;
  }

 private:
  int memory_;
  std::deque<Eigen::VectorXd> S_, Y_;
  std::deque<double> rho_;
};

}  // namespace

OptimizerResult lbfgs(const ObjectiveFn& f, Eigen::VectorXd x, const OptimizerOptions& options,
                      const LbfgsOptions& lo) {
  const Eigen::Index n = x.size();
  OptimizerRun eval(f, options);
  StopReason reason = StopReason::Iterations;
  Eigen::VectorXd g(n);
  double fx = eval.start(x, &g);
  if (eval.stopped()) return eval.result(std::move(x), fx, 0.0, 0, StopReason::Stopped);
  History history(lo.memory);
  Eigen::VectorXd d(n), xt(n);
  int k = 1;
  for (; k <= options.max_iterations; ++k) {
    if (g.squaredNorm() == 0.0) {
      reason = StopReason::Converged;
      --k;
      break;
    }
    double a0 = 1.0;
    double dphi0 = history.direction(g, d, a0);

    // Strong-Wolfe line search on φ(a) = f(x + a d) (Nocedal & Wright 3.5/3.6).
    auto probe = [&](double a) {
      Trial t;
      t.a = a;
      t.g.resize(n);
      xt = x + a * d;
      t.f = eval(xt, &t.g);
      t.d = std::isfinite(t.f) ? t.g.dot(d) : kInf;
      return t;
    };
    Trial zero{0.0, fx, dphi0, g};
    Trial best = zero;  // lowest φ with sufficient decrease
    auto note = [&](const Trial& t) {
      if (std::isfinite(t.f) && t.f <= fx + lo.c1 * t.a * dphi0 && t.f < best.f) best = t;
    };
    bool wolfe = false;
    auto zoom = [&](Trial low, Trial high) {
      for (int i = 0; i < 30; ++i) {
        Trial t = probe(cubic_step(low, high));
        note(t);
        if (!std::isfinite(t.f) || t.f > fx + lo.c1 * t.a * dphi0 || t.f >= low.f) {
          high = t;
        } else {
          if (std::abs(t.d) <= -lo.c2 * dphi0) {
            wolfe = true;
            return;
          }
          if (t.d * (high.a - low.a) >= 0) high = low;
          low = t;
        }
        if (std::abs(high.a - low.a) <= 1e-16 * std::max(1.0, std::abs(low.a))) return;
      }
    };
    Trial prev = zero;
    double a = a0;
    for (int i = 0; i < 30 && !wolfe; ++i) {
      Trial t = probe(a);
      note(t);
      if (!std::isfinite(t.f)) {  // outside the domain: shrink towards the last point
        a = prev.a + 0.25 * (a - prev.a);
        continue;
      }
      if (t.f > fx + lo.c1 * a * dphi0 || (i > 0 && t.f >= prev.f)) {
        zoom(prev, t);
        break;
      }
      if (std::abs(t.d) <= -lo.c2 * dphi0) {
        wolfe = true;
        break;
      }
      if (t.d >= 0) {
        zoom(t, prev);
        break;
      }
      prev = t;
      a *= 2.0;
    }
    if (best.a == 0.0) {
      if (!history.empty()) {  // retry once from steepest descent
        history.clear();
        --k;
        continue;
      }
      reason = StopReason::NoProgress;
      --k;
      break;
    }
    Eigen::VectorXd s = best.a * d;
    Eigen::VectorXd yv = best.g - g;
    double fold = fx;
    x += s;
    fx = best.f;
    g = best.g;
    history.push(s, yv);
    bool keep_going = eval.report(k, fx, g.norm(), &x);
    // Converged on a small step and a small change whose gradient predicts no
    // larger first-order decrease over a step of the same length.
    if (s.cwiseAbs().maxCoeff() < options.x_tolerance && std::abs(fold - fx) < options.f_tolerance &&
        g.norm() * s.norm() < options.f_tolerance) {
      reason = StopReason::Converged;
      break;
    }
    if (!keep_going) {
      reason = StopReason::Stopped;
      break;
    }
  }
  return eval.result(std::move(x), fx, g.norm(), std::clamp(k, 0, options.max_iterations), reason);
}

}  // namespace posemap::gp
