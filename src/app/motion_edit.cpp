// Trim and "in place" for a motion's download (motion_edit.h).
#include "app/motion_edit.h"

#include <cmath>

#include "base/error.h"

namespace posemap::app {

int travelling_joint(const motion::Skeleton& sk, int up_axis) {
  for (std::size_t j = 0; j < sk.joints.size(); ++j)
    for (const motion::Channel c : sk.joints[j].channels)
      if (motion::is_position(c) && motion::channel_axis(c) != up_axis) return static_cast<int>(j);
  return -1;
}

motion::Clip edit_for_download(const motion::Clip& clip, const DownloadEdit& e) {
  const int n = clip.frame_count();
  const int out = e.out < 0 ? n - 1 : e.out;
  if (e.in < 0 || e.in >= n || out >= n || out < e.in)
    fail("frames {} to {} are outside the motion's {} frames (in and out are 0 to {}, in <= out)", e.in, out, n, n - 1);
  motion::Clip c = clip;
  c.frames = clip.frames.middleRows(e.in, out - e.in + 1);
  if (!e.in_place) return c;
  const int j = travelling_joint(c.skeleton, e.up_axis);
  if (j < 0) return c;  // nothing travels
  const motion::Joint& joint = c.skeleton.joints[static_cast<std::size_t>(j)];
  for (std::size_t k = 0; k < joint.channels.size(); ++k) {
    const motion::Channel ch = joint.channels[k];
    if (!motion::is_position(ch) || motion::channel_axis(ch) == e.up_axis) continue;
    const Eigen::Index col = joint.first_channel + static_cast<Eigen::Index>(k);
    c.frames.col(col).setConstant(c.frames(0, col));
  }
  return c;
}

namespace {

// `rows` with row `at` repeated `n` more times after it.
template <typename M>
M with_repeats(const M& rows, Eigen::Index at, Eigen::Index n) {
  M out(rows.rows() + n, rows.cols());
  out.topRows(at + 1) = rows.topRows(at + 1);
  for (Eigen::Index i = 0; i < n; ++i) out.row(at + 1 + i) = rows.row(at);
  out.bottomRows(rows.rows() - at - 1) = rows.bottomRows(rows.rows() - at - 1);
  return out;
}

}  // namespace

std::vector<int> apply_holds(synth::SynthResult& r, const std::vector<double>& hold) {
  std::vector<int> added(r.key_frames.size(), 0);
  const double dt = r.clip.frame_time;
  // From the last key back, so the frames still to be shifted are the later ones.
  for (std::size_t k = r.key_frames.size(); k-- > 0;) {
    const int n = k < hold.size() && hold[k] > 0 ? static_cast<int>(std::lround(hold[k] / dt)) : 0;
    if (n <= 0) continue;
    added[k] = n;
    const int f = r.key_frames[k];
    r.clip.frames = with_repeats(r.clip.frames, f, n);
    r.path = with_repeats(r.path, f, n);
    Eigen::VectorXd h(r.height.size() + n);
    h << r.height.head(f + 1), Eigen::VectorXd::Constant(n, r.height(f)), r.height.tail(r.height.size() - f - 1);
    r.height = std::move(h);
    for (std::size_t j = k + 1; j < r.key_frames.size(); ++j) r.key_frames[j] += n;
    for (synth::Transition& t : r.transitions)
      if (t.frame > f) t.frame += n;
    for (auto& [a, b] : r.model_spans) {
      if (a > f) a += n;
      if (b > f) b += n;
    }
    for (auto& [a, b] : r.below_floor) {
      if (a > f) a += n;
      if (b > f) b += n;
    }
  }
  return added;
}

}  // namespace posemap::app
