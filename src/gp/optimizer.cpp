#include "gp/optimizer.h"

#include <chrono>
#include <memory>

#include <cmath>
#include <limits>
#include <utility>

#include "base/error.h"

namespace posemap::gp {

IterationCallback with_periodic(IterationCallback user, double seconds,
                                std::function<void(const Eigen::VectorXd& x)> every) {
  auto last = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  return [user = std::move(user), seconds, every = std::move(every), last](const IterationInfo& info) {
    const bool go = !user || user(info);
    const auto now = std::chrono::steady_clock::now();
    if (info.x && std::chrono::duration<double>(now - *last).count() >= seconds) {
      every(*info.x);
      *last = std::chrono::steady_clock::now();
    }
    return go;
  };
}

std::string stop_reason_name(StopReason r) {
  switch (r) {
    case StopReason::Iterations: return "iterations";
    case StopReason::Converged: return "converged";
    case StopReason::Stopped: return "stopped";
    case StopReason::NoProgress: return "no-progress";
  }
  return "?";
}

double OptimizerRun::operator()(const Eigen::VectorXd& x, Eigen::VectorXd* grad) {
  // Once a stop is asked for, the trial points left in this iteration (SCG's
  // second evaluation, a line search's bracketing) count as failed without
  // being evaluated: the iteration ends at the best point so far and
  // report() stops, instead of a Ctrl-C waiting for the whole iteration.
  if (options_.stop && options_.stop->load()) return std::numeric_limits<double>::infinity();
  ++evaluations_;
  double v = f_(x, grad);
  if (!std::isfinite(v) || (grad && !grad->allFinite())) return std::numeric_limits<double>::infinity();
  return v;
}

double OptimizerRun::start(const Eigen::VectorXd& x, Eigen::VectorXd* grad) {
  ++evaluations_;
  double v = f_(x, grad);
  if (grad && !grad->allFinite()) v = std::numeric_limits<double>::infinity();
  if (stopped()) return std::numeric_limits<double>::infinity();
  if (!std::isfinite(v)) fail("the objective is not finite at the starting point");
  return v;
}

bool OptimizerRun::report(int iteration, double objective, double gradient_norm, const Eigen::VectorXd* x) {
  IterationInfo info{iteration, objective, gradient_norm, evaluations_, x};
  bool keep_going = !options_.callback || options_.callback(info);
  return keep_going && !(options_.stop && options_.stop->load());
}

OptimizerResult OptimizerRun::result(Eigen::VectorXd x, double objective, double gradient_norm, int iterations,
                                     StopReason reason) const {
  OptimizerResult r;
  r.x = std::move(x);
  r.objective = objective;
  r.gradient_norm = gradient_norm;
  r.iterations = iterations;
  r.evaluations = evaluations_;
  r.reason = reason;
  return r;
}

}  // namespace posemap::gp
