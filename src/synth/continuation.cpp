#include "synth/continuation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "base/error.h"
#include "maps/pose_maps.h"
#include "synth/captured.h"

namespace posemap::synth {

namespace {

const gp::GpdmDynamics& need_dynamics(const model::PoseModel& model) {
  const gp::GpdmDynamics* d = model.gp().dynamics();
  if (!d)
    fail("--continue needs a model trained with dynamics (posemap train --dynamics 1 or 2); this model has none");
  return *d;
}

// The row before `row` in its clip, or -1 at a clip's start.
int previous_row(const model::PoseModel& model, int row) {
  for (const motion::Segment& s : model.segments())
    if (row >= s.first_row && row < s.first_row + s.rows) return row > s.first_row ? row - 1 : -1;
  return -1;
}

}  // namespace

Eigen::MatrixXd continuation_history(const model::PoseModel& model, const ResolvedKey& key) {
  const int order = need_dynamics(model).order();
  const Eigen::MatrixXd& X = model.latent();
  Eigen::MatrixXd h(order, X.cols());
  h.row(order - 1) = key.x.transpose();
  if (order == 1) return h;
  int row = -1;
  if (key.spec.kind == KeySpec::Kind::Frame) row = maps::training_row(model, key.spec.clip, key.spec.index);
  if (row >= 0 && previous_row(model, row) >= 0) {
    h.row(0) = X.row(previous_row(model, row));
    return h;
  }
  // The nearest training point that has one before it in its clip.
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int i = 0; i < X.rows(); ++i) {
    if (previous_row(model, i) < 0) continue;
    const double d = (X.row(i) - key.x.transpose()).squaredNorm();
    if (d < best_d) best_d = d, best = i;
  }
  h.row(0) = key.x.transpose();
  if (best >= 0) h.row(0) -= X.row(best) - X.row(previous_row(model, best));
  return h;
}

Eigen::MatrixXd continue_latent(const model::PoseModel& model, const ResolvedKey& key, int steps) {
  const gp::GpdmDynamics& d = need_dynamics(model);
  if (steps < 1 || steps > 100000) fail("--continue: {} steps of the dynamics (expected 1 to 100000)", steps);
  // The GPDM mean settles on a point after a second or so: where
  // its step falls below the training clips' own step there, a drift term
  // makes up the difference, the kernel-weighted mean of the training
  // clips' steps x_{i+1} − x_i near the point (eq. (3)'s weights without α),
  // so the motion goes on along the captured trajectories (method.md §6.6).
  const Eigen::MatrixXd& X = model.latent();
  std::vector<Eigen::Index> from;
  for (const auto& g : model.segments())
    for (int i = g.first_row; i + 1 < g.first_row + g.rows; ++i) from.push_back(i);
  const double gamma = model.gp().gamma();
  auto drift = [&](const Eigen::RowVectorXd& x, double* typical) {
    Eigen::RowVectorXd v = Eigen::RowVectorXd::Zero(X.cols());
    double sw = 0, len = 0;
    for (Eigen::Index i : from) {
      const double w = std::exp(-0.5 * gamma * (X.row(i) - x).squaredNorm());
      v += w * (X.row(i + 1) - X.row(i));
      len += w * (X.row(i + 1) - X.row(i)).norm();
      sw += w;
    }
    *typical = sw > 1e-12 ? len / sw : 0.0;
    return sw > 1e-12 ? Eigen::RowVectorXd(v / sw) : v;
  };
  // Away from the training points the mean is the kernel's linear term
  // θ3 zᵀz', a linear map that can grow geometrically: a first-order
  // continuation from the edge of the samples' model left the latent space
  // and reached 10¹⁰ in 80 steps, and its retiming asked for 1.2·10⁴ s.
  // The prediction ends where it leaves the training
  // points' box widened by a tenth: the motion ends there, as where the
  // dynamics settle.
  const maps::LatentBox box = maps::latent_box(model, 0.1);
  const Eigen::MatrixXd history = continuation_history(model, key);
  Eigen::MatrixXd all(history.rows() + steps, X.cols());
  all.topRows(history.rows()) = history;
  Eigen::Index made = 0;
  for (Eigen::Index s = 0; s < steps; ++s) {
    const Eigen::Index at = history.rows() + s;
    Eigen::RowVectorXd next = d.predict_next(all.topRows(at));
    const Eigen::RowVectorXd last = all.row(at - 1);
    double typical = 0;
    const Eigen::RowVectorXd v = from.empty() ? Eigen::RowVectorXd::Zero(X.cols()) : drift(last, &typical);
    const double step = (next - last).norm();
    if (typical > 0 && step < typical) next += (1.0 - step / typical) * v;
    if (!(next(0) >= box.x0 && next(0) <= box.x1 && next(1) >= box.y0 && next(1) <= box.y1)) break;
    all.row(at) = next;
    made = s + 1;
  }
  if (made == 0)
    fail("--continue: the dynamics lead out of the latent space at once from ({:.4g}, {:.4g}); continue from a key "
         "nearer the training clips", key.x.x(), key.x.y());
  return all.middleRows(history.rows(), made);
}

std::vector<ResolvedKey> continuation_keys(const model::PoseModel& model, const ResolvedKey& key, int steps,
                                           int stride) {
  const Eigen::MatrixXd X = continue_latent(model, key, steps);
  std::vector<ResolvedKey> keys{key};
  stride = std::max(stride, 1);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    if ((i + 1) % stride != 0 && i + 1 != X.rows()) continue;
    ResolvedKey k;
    k.x = X.row(i).head<2>().transpose();
    k.spec.kind = KeySpec::Kind::Latent;
    k.spec.x = k.x;
    k.spec.text = fmt::format("x:{},{}", k.x.x(), k.x.y());
    k.description = fmt::format("dynamics step {} at ({:.4g}, {:.4g})", i + 1, k.x.x(), k.x.y());
    keys.push_back(std::move(k));
  }
  return keys;
}

SynthResult synthesize_continuation(const model::PoseModel& model, const ResolvedKey& key, double seconds,
                                    SynthOptions o) {
  if (!(seconds > 0) || !std::isfinite(seconds) || seconds > 3600)
    fail("--continue {}: expected a positive number of seconds (at most 3600)", seconds);
  if (model.latent_dim() != 2)
    fail("synthesis needs a 2-D latent space; this model has {} latent dimension(s)", model.latent_dim());
  // Captured frames need no dynamics: the clips play on, cycle to cycle.
  if (o.source == Source::Captured) {
    SynthResult r = detail::continue_captured(model, key, seconds, o);
    check_frames_finite(r.clip);
    return r;
  }
  need_dynamics(model);
  o.path = PathKind::Spline;
  o.tempo_data = true;
  o.duration = 0;
  o.segment_seconds.clear();
  // Keys every quarter second or so: the data tempo gives each segment a
  // whole number of frames, which on a segment of one or two frames is far
  // from the time it needs; the spline through them keeps to the predicted
  // points in between, which lie close together.
  const int stride = std::max(1, static_cast<int>(std::lround(0.25 / model.frame_time())));
  // Pass 1: as many steps as training frames in `seconds`; pass 2: scaled
  // by the time pass 1 took at the training clips' pace.
  // (Whole strides, so the last segment is no shorter than the others.)
  auto whole = [stride](double n) { return std::max(1, static_cast<int>(std::lround(n / stride))) * stride; };
  // The time is not proportional to the steps where the mean's first steps
  // are long or it settles later, so up to eight passes: scaled by the ratio,
  // bisected once the time asked is bracketed, and at most 4× the first
  // guess (beyond that the dynamics have settled; the result is the closest).
  const int first = whole(seconds / model.frame_time());
  int steps = first, lo = 0, hi = 0, most = std::min(4 * first, 100000);
  SynthResult best;
  double best_err = std::numeric_limits<double>::infinity();
  for (int pass = 0; pass < 8; ++pass) {
    // Fewer points than asked: the prediction left the latent space, and
    // more steps would add nothing.
    const int predicted = static_cast<int>(continue_latent(model, key, steps).rows());
    if (predicted < steps) most = steps = predicted;
    SynthResult r = synthesize(model, continuation_keys(model, key, steps, stride), o);
    const double took = r.clip.frame_count() > 1 ? (r.clip.frame_count() - 1) * r.clip.frame_time : 0.0;
    const double err = std::abs(took - seconds);
    if (err < best_err) best_err = err, best = std::move(r);
    if (err <= stride * model.frame_time() / 2) break;
    if (took < seconds) lo = std::max(lo, steps);
    else hi = hi ? std::min(hi, steps) : steps;
    // Whole strides while far off; single steps once bracketed (the last
    // key is the last point whatever the stride).
    int next = took > 0 ? whole(steps * seconds / took) : 2 * steps;
    if (lo && hi && (next <= lo || next >= hi)) next = (lo + hi) / 2;
    next = std::clamp(next, 1, most);
    if (next == steps || (lo && hi && hi - lo <= 1)) break;
    steps = next;
  }
  return best;
}

}  // namespace posemap::synth
