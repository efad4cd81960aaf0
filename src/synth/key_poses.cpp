#include "synth/key_poses.h"

#include <algorithm>
#include <cmath>

#include "maps/pose_maps.h"

namespace posemap::synth {

void blend_in_frame_keys(const model::PoseModel& model, const std::vector<ResolvedKey>& keys,
                         const std::vector<int>& key_frames, const std::vector<Eigen::Index>& velocity_cols,
                         double frame_time, double seconds, Eigen::MatrixXd& F) {
  const Eigen::Index T = F.rows();
  Eigen::MatrixXd Y;
  for (size_t k = 0; k < keys.size() && k < key_frames.size(); ++k) {
    if (keys[k].spec.kind != KeySpec::Kind::Frame) continue;
    if (Y.size() == 0) Y = model.training_features();
    const int row = maps::training_row(model, keys[k].spec.clip, keys[k].spec.index);
    const Eigen::Index t = key_frames[k];
    if (row < 0 || row >= Y.rows() || t < 0 || t >= T) continue;
    Eigen::RowVectorXd delta = Y.row(row) - F.row(t);
    for (Eigen::Index c : velocity_cols) delta[c] = 0;
    long w = std::max(1L, std::lround(seconds / std::max(frame_time, 1e-9)));
    if (k > 0) w = std::min<long>(w, std::max(1L, static_cast<long>(t - key_frames[k - 1])));
    if (k + 1 < key_frames.size()) w = std::min<long>(w, std::max(1L, static_cast<long>(key_frames[k + 1] - t)));
    for (long d = -w + 1; d < w; ++d) {
      const long f = static_cast<long>(t) + d;
      if (f < 0 || f >= T) continue;
      const double u = static_cast<double>(std::labs(d)) / static_cast<double>(w);
      F.row(f) += delta * (1.0 - u * u * u * (10.0 - 15.0 * u + 6.0 * u * u));
    }
  }
}

Eigen::RowVectorXd model_key_pose(const model::PoseModel& model, const ResolvedKey& key) {
  if (key.spec.kind == KeySpec::Kind::Frame) {
    const int row = maps::training_row(model, key.spec.clip, key.spec.index);
    return model.encoding().decode_pose(model.training_features().row(row));
  }
  Eigen::MatrixXd x = key.x.transpose();
  return model.pose_channels(x).row(0);
}

}  // namespace posemap::synth
