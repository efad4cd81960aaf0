// The inverse mapping of a pose model (docs/inverse-mapping.md): the GP's
// x*(y) (gp/projection.h), then a guard in joint positions (eq. I4).  The
// GP's own guard keeps x* no worse than the best start in the model's scaled
// features, but a small feature error is not a small joint error where the
// model overfits: between training points f(x) can be a pose no capture
// holds.  So the answer is the candidate whose decoded pose is nearest to y
// in world joint positions (pelvis at the origin, heading removed): x*
// itself, or the latent point of the training frame whose reconstruction
// f(x_i) is nearest to y in those positions (of a sparse model, among the
// training frames its start index keeps near y in features: gp/projection.h,
// SparseStartIndex); then a local polish of that point on the same joint
// error (eq. I5).
#pragma once

#include <Eigen/Core>

#include "gp/projection.h"
#include "model/pose_model.h"

namespace posemap::model {

struct PoseProjection {
  Eigen::MatrixXd latent;  // one row per feature row
  int from_training = 0;   // rows where a training frame's point was nearer in joints (the rest keep x*(y))
  int polished = 0;        // rows moved by the local polish (eq. I5)
};

// `joint_guard` false: the GP's x*(y) alone (as gp::project_features).  A
// matrix model (no skeleton) has no joints: x*(y) alone.
PoseProjection project_poses(const PoseModel& model, const Eigen::MatrixXd& features,
                             const gp::ProjectOptions& options = {}, bool joint_guard = true);

}  // namespace posemap::model
