#include "gp/scg.h"

#include <algorithm>
#include <cmath>
#include <limits>


namespace posemap::gp {

// Netlab's scg.m, step for step, with two deliberate differences from GPc's
// C++ port (see ../shared/bench/README.md): the scale update uses β·κ with
// κ = |d|² as in Møller's paper, and a tiny step with no change of f counts
// as convergence only when the local quadratic model (from the curvature θ
// measured along d) also predicts a decrease below f_tolerance.  Objective
// values of +inf (or NaN) at a trial point count as a failed step.
OptimizerResult scg(const ObjectiveFn& f, Eigen::VectorXd x, const OptimizerOptions& options,
                    const ScgOptions& scg_options) {
  constexpr double kSigma0 = 1e-4, kBetaMin = 1e-15, kBetaMax = 1e100;
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Index n = x.size();
  OptimizerRun eval(f, options);
  StopReason reason = StopReason::Iterations;

  Eigen::VectorXd gradnew(n), gradold(n), gplus(n), gcand(n), xplus(n), xnew(n);
  double fold = eval.start(x, &gradnew);
  if (eval.stopped()) return eval.result(std::move(x), fold, 0.0, 0, StopReason::Stopped);
  double fnow = fold;
  Eigen::VectorXd d = -gradnew;
  bool success = true;
  Eigen::Index nsuccess = 0;
  double beta = std::clamp(scg_options.initial_scale, kBetaMin, kBetaMax), mu = 0.0, kappa = 0.0, theta = 0.0;
  int j = 1;
  for (; j <= options.max_iterations; ++j) {
    if (success) {
      mu = d.dot(gradnew);
      if (mu >= 0) {
        d = -gradnew;
        mu = d.dot(gradnew);
      }
      kappa = d.squaredNorm();
      if (kappa < std::numeric_limits<double>::epsilon()) {
        reason = StopReason::Converged;  // the gradient is zero
        --j;
        break;
      }
      double sigma = kSigma0 / std::sqrt(kappa);
      xplus = x + sigma * d;
      double fplus = eval(xplus, &gplus);
      theta = std::isfinite(fplus) ? d.dot(gplus - gradnew) / sigma : 0.0;
      if (!std::isfinite(theta)) theta = 0.0;
    }
    // Increase the effective curvature until the Hessian model is positive definite.
    double delta = theta + beta * kappa;
    if (delta <= 0) {
      delta = beta * kappa;
      beta = beta - theta / kappa;
    }
    double alpha = -mu / delta;
    xnew = x + alpha * d;
    double fnew = eval(xnew, &gcand);
    // Comparison of actual and predicted decrease (≥ 0 means f went down).
    double Delta = std::isfinite(fnew) ? 2.0 * (fnew - fold) / (alpha * mu) : -inf;
    if (!std::isfinite(Delta) && std::isfinite(fnew)) Delta = -inf;
    success = Delta >= 0;
    bool converged = false;
    if (success) {
      ++nsuccess;
      double step = (alpha * d).cwiseAbs().maxCoeff();
      double predicted = theta > 0 ? mu * mu / (2.0 * theta) : inf;
      converged = step < options.x_tolerance && std::abs(fnew - fold) < options.f_tolerance &&
                  predicted < options.f_tolerance;
      x = xnew;
      fnow = fnew;
      fold = fnew;
      gradold = gradnew;
      gradnew = gcand;
      if (gradnew.squaredNorm() == 0.0) converged = true;
    }
    if (Delta < 0.25) beta = std::min(4.0 * beta, kBetaMax);
    if (Delta > 0.75) beta = std::max(0.5 * beta, kBetaMin);
    if (nsuccess == n) {
      d = -gradnew;
      nsuccess = 0;
    } else if (success) {
      double gamma = (gradold - gradnew).dot(gradnew) / mu;
      d = gamma * d - gradnew;
    }
    bool keep_going = eval.report(j, fnow, gradnew.norm(), &x);
    if (converged) {
      reason = StopReason::Converged;
      break;
    }
    if (!success && beta >= kBetaMax) {
      reason = StopReason::NoProgress;  // the step is numerically zero
      break;
    }
    if (!keep_going) {
      reason = StopReason::Stopped;
      break;
    }
  }
  return eval.result(std::move(x), fnow, gradnew.norm(), std::min(j, options.max_iterations), reason);
}

}  // namespace posemap::gp
