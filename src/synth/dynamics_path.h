// Paths between keys guided by the model's GPDM dynamics (method.md §6.7):
// each segment is the bridge of (M12), the latent points that follow the
// dynamics' mean prediction (M10) from one key and arrive at the next, with
// the number of steps chosen among the free rollout's first approach to the
// next key and the training clips' pace along the chord.  Synthesis joins
// the points by one C² spline through them and the keys.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <vector>

#include "model/pose_model.h"
#include "synth/synth.h"

namespace posemap::synth {

struct DynamicsRoute {
  std::vector<Eigen::Vector2d> points;  // the keys and the guided points between them, in order
  std::vector<std::size_t> key_index;   // where each key is in `points`
  std::vector<DynamicsSegment> segments;
};

// Throws Error naming --path dynamics when the model has no dynamics.
// `stride`: keep every stride-th step of a bridge as a spline point (the
// last always), so the spline stays close to it without following its
// per-row jitter.
DynamicsRoute dynamics_route(const model::PoseModel& model, const std::vector<ResolvedKey>& keys, int stride);

}  // namespace posemap::synth
