#include "synth/dynamics_path.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "base/error.h"
#include "gp/gpdm.h"
#include "synth/continuation.h"
#include "synth/path_tools.h"

namespace posemap::synth {

namespace {

constexpr int kMaxSteps = 1500;  // per segment: 25 s of rows at 60 per second

// Interior start points: the chord, or the free rollout bent to end at `b`
// (x_t + t/T (b − x_T)), which keeps the dynamics' own course.
Eigen::MatrixXd chord(const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& b, int steps) {
  Eigen::MatrixXd m(steps - 1, a.size());
  for (int t = 1; t < steps; ++t) m.row(t - 1) = a + (b - a) * (static_cast<double>(t) / steps);
  return m;
}

Eigen::MatrixXd bent(const Eigen::MatrixXd& roll, const Eigen::RowVectorXd& b, int steps) {
  Eigen::MatrixXd m(steps - 1, roll.cols());
  const Eigen::RowVectorXd miss = b - roll.row(steps - 1);
  for (int t = 1; t < steps; ++t) m.row(t - 1) = roll.row(t - 1) + miss * (static_cast<double>(t) / steps);
  return m;
}

// The free rollout's first approach to b: the first local minimum of the
// distance that is within 1.5 × the closest approach (a later, closer pass
// after another cycle would make the motion go round again).
int first_approach(const Eigen::MatrixXd& roll, const Eigen::RowVectorXd& b) {
  const Eigen::VectorXd dist = (roll.rowwise() - b).rowwise().norm();
  const double best = dist.minCoeff();
  for (Eigen::Index t = 0; t < dist.size(); ++t) {
    const bool local = (t == 0 || dist(t) <= dist(t - 1)) && (t + 1 == dist.size() || dist(t) <= dist(t + 1));
    if (local && dist(t) <= 1.5 * best + 1e-12) return static_cast<int>(t) + 1;
  }
  return static_cast<int>(dist.size());
}

}  // namespace

DynamicsRoute dynamics_route(const model::PoseModel& model, const std::vector<ResolvedKey>& keys, int stride) {
  const gp::GpdmDynamics* d = model.gp().dynamics();
  if (!d) fail("--path dynamics needs a model trained with dynamics (posemap train --dynamics 1 or 2); this model has none");
  stride = std::max(stride, 1);
  DynamicsRoute route;
  route.points.push_back(keys.front().x);
  route.key_index.push_back(0);
  Eigen::MatrixXd history = continuation_history(model, keys.front());
  const detail::TempoField tempo(model);  // built once, not per key
  for (std::size_t k = 0; k + 1 < keys.size(); ++k) {
    const Eigen::RowVectorXd a = history.bottomRows(1), b = keys[k + 1].x.transpose();
    // The training clips' pace along the chord (units per row).
    const double pace = std::max(0.5 * (tempo.at(keys[k].x) + tempo.at(keys[k + 1].x)), 1e-9);
    const int paced = std::clamp(static_cast<int>(std::lround((b - a).norm() / pace)), 2, kMaxSteps);
    // Long enough for the dynamics to come round a cycle (a walk's is about
    // a second) even where the chord is short.
    const int horizon = std::max(4 * paced + 8, static_cast<int>(std::lround(4.0 / model.frame_time())));
    const Eigen::MatrixXd roll = d->rollout(history, std::min(horizon, kMaxSteps));
    std::vector<int> candidates{paced, std::min(2 * paced, kMaxSteps), std::max(first_approach(roll, b), 2)};
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    gp::DynamicsBridge best;
    best.energy = std::numeric_limits<double>::infinity();
    for (int steps : candidates) {
      for (const Eigen::MatrixXd& init : {bent(roll, b, steps), chord(a, b, steps)}) {
        gp::DynamicsBridge br = gp::bridge_dynamics(*d, history, b, init);
        if (br.energy < best.energy) best = std::move(br);
      }
    }
    const int steps = static_cast<int>(best.points.rows());
    DynamicsSegment seg;
    seg.steps = steps;
    seg.energy = best.energy;
    seg.chord_energy = gp::bridge_energy(*d, history, [&] {
      Eigen::MatrixXd c(steps, a.size());
      if (steps > 1) c.topRows(steps - 1) = chord(a, b, steps);
      c.row(steps - 1) = b;
      return c;
    }());
    route.segments.push_back(seg);
    for (int t = 0; t + 1 < steps; ++t)
      if ((t + 1) % stride == 0 && steps - 1 - t >= stride / 2) route.points.push_back(best.points.row(t).transpose());
    route.points.push_back(keys[k + 1].x);
    route.key_index.push_back(route.points.size() - 1);
    // The next segment starts with this one's last `order` points.
    Eigen::MatrixXd all(history.rows() + steps, history.cols());
    all << history, best.points;
    history = all.bottomRows(d->order());
  }
  return route;
}

}  // namespace posemap::synth
