// The training run the dense and the sparse model share (internal to gp/):
// the optimiser from a start on the model's objective, periodic
// checkpoints of a copy of the model, and the model set to the optimum.
#pragma once

#include <Eigen/Core>
#include <fmt/format.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <type_traits>

#include "gp/lbfgs.h"
#include "gp/scg.h"
#include "gp/sgplvm.h"

namespace posemap::gp::detail {

// Model: Sgplvm or SparseSgplvm; make(model) builds its objective (as f).
template <class Model, class Objective, class Make>
class TrainRun {
 public:
  TrainRun(Model& model, Objective& f, Make make) : model_(model), f_(f), make_(std::move(make)) {}

  // From p0 (the model's parameters, or what `unwrap` maps to them: the
  // back-constraints') on fn (f's evaluation, or its wrapping); `report`
  // holds the initial objective, `start` the run's start.
  TrainReport run(const ObjectiveFn& fn, const Eigen::VectorXd& p0, const TrainOptions& options, TrainReport report,
                  std::chrono::steady_clock::time_point start,
                  const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& unwrap = {}) {
    OptimizerOptions oo = options.optimizer_options;
    if (options.checkpoint) {
      // A copy at the current point, its scales from one evaluation there
      // (profile mode) by a second objective, so f's state is left alone.
      oo.callback = with_periodic(oo.callback, options.checkpoint_seconds, [&](const Eigen::VectorXd& at) {
        Model copy = model_;
        const Eigen::VectorXd x = unwrap ? unwrap(at) : at;
        Objective g = make_(copy);
        g.evaluate(x, nullptr);
        copy.set_parameters(x, g.last_log_scales());
        options.checkpoint(std::make_shared<const Model>(std::move(copy)));
      });
    }
    f_.set_stop(oo.stop);
    OptimizerKind kind = options.optimizer;
    if (kind == OptimizerKind::Auto) kind = std::is_same_v<Model, Sgplvm> ? OptimizerKind::Scg : OptimizerKind::Lbfgs;
    OptimizerResult r = kind == OptimizerKind::Scg ? scg(fn, p0, oo) : lbfgs(fn, p0, oo);
    f_.set_stop(nullptr);  // the closing evaluation below must run whole
    if (unwrap) r.x = unwrap(r.x);
    report.objective = f_.evaluate(r.x, nullptr);
    report.peer_objective = f_.last_peer_objective();
    model_.set_parameters(r.x, f_.last_log_scales());
    report.optimizer = kind;
    report.iterations = r.iterations;
    report.evaluations = r.evaluations;
    report.reason = r.reason;
    if (f_.jitter_events() > 0)
      default_warning(fmt::format("jitter was needed in {} of {} evaluations", f_.jitter_events(), r.evaluations));
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return report;
  }

 private:
  Model& model_;
  Objective& f_;
  Make make_;
};

// L (or, with `peer`, E) at the model's current parameters, on an objective
// make(quiet warnings) builds.
template <class Model, class Make>
double objective_now(const Model& model, Make make, bool peer) {
  auto f = make([](const std::string&) {});
  const double value = f.evaluate(model.parameters(), nullptr);
  return peer ? f.last_peer_objective() : value;
}

}  // namespace posemap::gp::detail
