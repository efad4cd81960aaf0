// What the optimisers (scg.h, lbfgs.h) share: the objective's signature, the
// per-iteration callback (progress, stop) and the result.
#pragma once

#include <Eigen/Core>

#include <atomic>
#include <functional>
#include <string>

namespace posemap::gp {

// f(x); when `grad` is not null also ∇f(x) into it.  An objective returns
// +inf (not NaN) where it cannot be evaluated; the optimisers then back off.
using ObjectiveFn = std::function<double(const Eigen::VectorXd& x, Eigen::VectorXd* grad)>;

struct IterationInfo {
  int iteration = 0;       // 1-based, after the iteration
  double objective = 0.0;  // at the current (best) point
  double gradient_norm = 0.0;
  int evaluations = 0;     // objective evaluations so far
  const Eigen::VectorXd* x = nullptr;  // the current (best) point, for checkpoints
};

// Called after every iteration; returning false stops the optimiser there.
using IterationCallback = std::function<bool(const IterationInfo&)>;

struct OptimizerOptions {
  int max_iterations = 1000;
  // Converged when a successful step moves no coordinate more than
  // x_tolerance AND changes f by less than f_tolerance (netlab's options 2
  // and 3) AND the gradient itself predicts no larger decrease (our guard
  // against GPc's false stops on tiny steps).  0 disables the test.
  double x_tolerance = 1e-8;
  double f_tolerance = 1e-8;
  IterationCallback callback;
  // Checked before every evaluation (a SIGINT handler sets it); objectives
  // that take the same flag (SgplvmObjective::set_stop) also give up inside
  // an evaluation, returning +inf.
  const std::atomic<bool>* stop = nullptr;
};

// `user` (may be empty), and after an iteration at least `seconds` after the
// previous call (or the start), `every(x)` at the current point: training's
// checkpoints.
IterationCallback with_periodic(IterationCallback user, double seconds,
                                std::function<void(const Eigen::VectorXd& x)> every);

enum class StopReason { Iterations, Converged, Stopped, NoProgress };
std::string stop_reason_name(StopReason r);

// How a run ended: what an optimiser's result and a training report share.
struct RunSummary {
  double objective = 0.0;  // at the end (the best point seen)
  int iterations = 0;
  int evaluations = 0;
  StopReason reason = StopReason::Iterations;
};

struct OptimizerResult : RunSummary {
  Eigen::VectorXd x;  // the best point seen (the optimisers only move downhill)
  double gradient_norm = 0.0;
};

// The bookkeeping both optimisers share: evaluations are counted, and a
// non-finite value or gradient counts as +inf (a failed trial point); after
// each iteration the progress callback and the stop flag are consulted.
class OptimizerRun {
 public:
  OptimizerRun(const ObjectiveFn& f, const OptimizerOptions& options) : f_(f), options_(options) {}
  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd* grad);
  // The first evaluation; throws Error when the start is not finite, unless
  // a stop was asked for during it (then +inf: the caller checks stopped()).
  double start(const Eigen::VectorXd& x, Eigen::VectorXd* grad);
  bool stopped() const { return options_.stop && options_.stop->load(); }
  // After iteration `iteration`: false when the callback or the stop flag
  // asks to stop.
  bool report(int iteration, double objective, double gradient_norm, const Eigen::VectorXd* x = nullptr);
  int evaluations() const { return evaluations_; }
  OptimizerResult result(Eigen::VectorXd x, double objective, double gradient_norm, int iterations,
                         StopReason reason) const;

 private:
  const ObjectiveFn& f_;
  const OptimizerOptions& options_;
  int evaluations_ = 0;
};

}  // namespace posemap::gp
