#include "synth/references.h"

#include <algorithm>
#include <limits>

#include "synth/synth.h"

namespace posemap::synth {

std::vector<motion::Clip> training_reconstruction(const model::PoseModel& model) {
  model.require_motion("the training reconstruction");
  std::vector<motion::Clip> out;
  for (const auto& seg : model.segments()) {
    Eigen::MatrixXd X = model.latent().middleRows(seg.first_row, seg.rows);
    Eigen::MatrixXd F;
    model.predict(X, &F, nullptr);
    motion::Clip c;
    c.name = seg.name;
    c.skeleton = model.skeleton();
    c.frame_time = model.frame_time();
    c.frames = model.encoding().decode(F);
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<motion::Clip> captured_clips(const model::PoseModel& model) {
  model.require_motion("the captured clips");
  const Eigen::MatrixXd Y = model.training_features();
  std::vector<motion::Clip> out;
  for (const auto& seg : model.segments()) {
    motion::Clip c;
    c.name = seg.name;
    c.skeleton = model.skeleton();
    c.frame_time = model.frame_time();
    c.frames = model.encoding().decode(Y.middleRows(seg.first_row, seg.rows));
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<int> clips_along(const model::PoseModel& model, const Eigen::MatrixXd& path, double min_share) {
  const Eigen::MatrixXd& X = model.latent();
  const auto& segs = model.segments();
  std::vector<int> clip_of(static_cast<size_t>(X.rows()), 0);
  for (size_t s = 0; s < segs.size(); ++s)
    for (int i = 0; i < segs[s].rows; ++i) clip_of[static_cast<size_t>(segs[s].first_row + i)] = static_cast<int>(s);
  std::vector<int> votes(segs.size(), 0);
  for (Eigen::Index f = 0; f < path.rows(); ++f) {
    Eigen::Index best = 0;
    (X.rowwise() - path.row(f)).rowwise().squaredNorm().minCoeff(&best);
    ++votes[static_cast<size_t>(clip_of[static_cast<size_t>(best)])];
  }
  std::vector<int> out;
  if (votes.empty()) return out;
  const int most = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
  for (size_t s = 0; s < votes.size(); ++s)
    if (static_cast<int>(s) == most || (votes[s] > 0 && votes[s] >= min_share * static_cast<double>(path.rows()))) out.push_back(static_cast<int>(s));
  return out;
}

std::vector<motion::Clip> pick_clips(const std::vector<motion::Clip>& clips, const std::vector<int>& which) {
  std::vector<motion::Clip> out;
  for (int i : which)
    if (i >= 0 && i < static_cast<int>(clips.size())) out.push_back(clips[static_cast<size_t>(i)]);
  return out;
}

}  // namespace posemap::synth
