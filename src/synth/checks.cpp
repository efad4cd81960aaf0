// The checks every caller of synthesis gets (synth.h): keys near the latent
// box, and no non-finite number in a motion.
#include <fmt/format.h>

#include <cmath>

#include "base/error.h"
#include "synth/synth.h"

namespace posemap::synth {

void check_key_near_box(const maps::LatentBox& b, const Eigen::Vector2d& x, std::string_view what) {
  const double wx = b.x1 - b.x0, wy = b.y1 - b.y0;
  if (!x.allFinite() || x[0] < b.x0 - wx || x[0] > b.x1 + wx || x[1] < b.y0 - wy || x[1] > b.y1 + wy)
    fail("{} = ({:.4g}, {:.4g}) is far outside the latent box [{:.4g}, {:.4g}] x [{:.4g}, {:.4g}] (at most one box "
         "width beyond it)",
         what, x[0], x[1], b.x0, b.x1, b.y0, b.y1);
}

void check_latent_keys(const model::PoseModel& model, const std::vector<KeySpec>& keys) {
  const maps::LatentBox box = maps::latent_box(model);
  for (const KeySpec& k : keys)
    if (k.kind == KeySpec::Kind::Latent) check_key_near_box(box, k.x, "key " + k.text);
}

void check_frames_finite(const motion::Clip& clip) {
  const auto& f = clip.frames;
  for (Eigen::Index i = 0; i < f.rows(); ++i)
    for (Eigen::Index c = 0; c < f.cols(); ++c)
      if (!std::isfinite(f(i, c)))
        fail("the synthesised motion has a number that is not finite at frame {}, channel {} (the model gives no "
             "pose there: check its file, or choose keys nearer the training poses)",
             i, c);
}

}  // namespace posemap::synth
