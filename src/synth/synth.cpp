#include "synth/synth.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <queue>

#include "base/error.h"
#include "synth/captured.h"
#include "synth/dynamics_path.h"
#include "synth/path_tools.h"
#include "synth/training_feet.h"
#include "model/pose_source.h"
#include "synth/key_poses.h"
#include "synth/references.h"

namespace posemap::synth {

using namespace detail;
namespace {

constexpr const char* kKeyForms =
    "x:X,Y, frame:CLIP:INDEX, query:LABELS[@RANK] or pose:FILE.bvh:FRAME";

bool to_double(std::string_view s, double& v) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size() && !s.empty() && std::isfinite(v);
}
bool to_int(std::string_view s, int& v) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size() && !s.empty();
}

}  // namespace

KeySpec parse_key_spec(std::string_view text) {
  KeySpec k;
  k.text = std::string(text);
  if (text.starts_with("x:")) {
    std::string_view r = text.substr(2);
    auto comma = r.find(',');
    double a, b;
    if (comma == std::string_view::npos || !to_double(r.substr(0, comma), a) || !to_double(r.substr(comma + 1), b))
      fail("key '{}': expected x:X,Y with two numbers (e.g. x:0.5,-1.2)", text);
    k.kind = KeySpec::Kind::Latent;
    k.x = {a, b};
    return k;
  }
  if (text.starts_with("frame:")) {
    std::string_view r = text.substr(6);
    auto colon = r.rfind(':');
    if (colon == std::string_view::npos || colon == 0 || !to_int(r.substr(colon + 1), k.index))
      fail("key '{}': expected frame:CLIP:INDEX (INDEX 0-based, -1 for the last)", text);
    k.kind = KeySpec::Kind::Frame;
    k.clip = std::string(r.substr(0, colon));
    return k;
  }
  if (text.starts_with("query:")) {
    std::string_view r = text.substr(6);
    auto at = r.find('@');
    k.kind = KeySpec::Kind::Query;
    k.labels = maps::parse_labels(r.substr(0, at));
    if (at != std::string_view::npos && (!to_int(r.substr(at + 1), k.rank) || k.rank < 1))
      fail("key '{}': the rank after @ must be a positive integer (1 = best)", text);
    return k;
  }
  if (text.starts_with("pose:")) {
    std::string_view r = text.substr(5);
    auto colon = r.rfind(':');
    if (colon == std::string_view::npos || colon == 0 || !to_int(r.substr(colon + 1), k.index))
      fail("key '{}': expected pose:FILE.bvh:FRAME", text);
    k.kind = KeySpec::Kind::Pose;
    k.file = std::string(r.substr(0, colon));
    return k;
  }
  fail("key '{}': unknown form (expected {})", text, kKeyForms);
}

std::vector<ResolvedKey> resolve_keys(const model::PoseModel& model, const std::vector<KeySpec>& keys,
                                      const QueryContext& context) {
  if (model.latent_dim() != 2)
    fail("synthesis needs a 2-D latent space; this model has {} latent dimension(s)", model.latent_dim());
  std::optional<maps::PoseMaps> query_maps;
  std::vector<ResolvedKey> out;
  for (const KeySpec& k : keys) {
    ResolvedKey r;
    r.spec = k;
    switch (k.kind) {
      case KeySpec::Kind::Latent:
        r.x = k.x;
        r.description = fmt::format("latent point ({:.4g}, {:.4g})", k.x.x(), k.x.y());
        break;
      case KeySpec::Kind::Frame: {
        int row = maps::training_row(model, k.clip, k.index);
        r.x = model.latent().row(row).head<2>().transpose();
        r.description = fmt::format("{} frame {} (training row {})", k.clip, k.index, row);
        break;
      }
      case KeySpec::Kind::Pose: {
        model::PoseFromFile pose = model::read_pose_frame(model, k.file, k.index);
        Eigen::MatrixXd x = model.project(pose.features);
        r.x = x.row(0).head<2>().transpose();
        r.description = fmt::format("{} frame {} (inverse mapping)", k.file, k.index);
        break;
      }
      case KeySpec::Kind::Query: {
        if (!query_maps) {
          query_maps = maps::compute_maps(model, context.maps);
        }
        maps::Query q{k.labels, context.maps.levels, context.threshold};
        maps::QueryAnswer a = maps::run_query(model, *query_maps, q);
        bool use_nearest = a.empty() && context.nearest && !a.nearest.empty();
        if (a.empty() && !use_nearest)
          fail("key '{}': the query has no answer: {}{}", k.text, a.message,
               a.nearest.empty() ? "" : " (--nearest uses the closest match instead)");
        const std::vector<maps::Candidate>& list = use_nearest ? a.nearest : a.candidates;
        if (k.rank > static_cast<int>(list.size()))
          fail("key '{}': the query has {} candidate(s); rank {} does not exist", k.text, list.size(), k.rank);
        const maps::Candidate& c = list[static_cast<size_t>(k.rank - 1)];
        r.x = c.x;
        r.description = fmt::format("query {} {} {} at ({:.4g}, {:.4g}), h = {:.4g}{}", maps::format_labels(k.labels),
                                    use_nearest ? "nearest match" : "candidate", k.rank, c.x.x(), c.x.y(), c.height,
                                    use_nearest ? fmt::format(" (no exact answer; levels L{} L{} L{} L{} L{}, {} step(s) off)",
                                                              c.level[0], c.level[1], c.level[2], c.level[3], c.level[4],
                                                              a.nearest_distance)
                                                : std::string());
        r.answer = std::move(a);
        break;
      }
    }
    out.push_back(std::move(r));
  }
  return out;
}

Source parse_source(std::string_view text) {
  if (text == "captured") return Source::Captured;
  if (text == "model") return Source::Model;
  fail("unknown source '{}' (expected captured or model)", text);
}

std::string source_name(Source source) { return source == Source::Captured ? "captured" : "model"; }

PathKind parse_path_kind(std::string_view text) {
  if (text == "linear") return PathKind::Linear;
  if (text == "spline") return PathKind::Spline;
  if (text == "confident") return PathKind::Confident;
  if (text == "dynamics") return PathKind::Dynamics;
  fail("unknown path '{}' (expected linear, spline, confident or dynamics)", text);
}

std::string path_kind_name(PathKind kind) {
  switch (kind) {
    case PathKind::Linear: return "linear";
    case PathKind::Spline: return "spline";
    case PathKind::Confident: return "confident";
    case PathKind::Dynamics: return "dynamics";
  }
  return "linear";
}

bool uses_data_tempo(const SynthOptions& o) {
  return o.tempo_data || (o.segment_seconds.empty() && !(o.duration > 0) && o.frames_per_segment <= 0);
}

double latent_speed_near(const model::PoseModel& model, const Eigen::Vector2d& x) {
  return TempoField(model).at(x);
}

double source_frame_time(const model::PoseModel& model) {
  int step = model.segments().empty() ? 1 : std::max(1, model.segments().front().step);
  return model.frame_time() / step;
}

namespace {

// One synthesis (method.md §6), stage by stage: the checks, the latent path
// (1), its retiming (2: the time each dense step needs, then where the frames
// fall), the floor along the curve, the decoded clip (3) and the feet (4).
// Members hold what a later stage reads of an earlier one.
class Synthesis {
 public:
  Synthesis(const model::PoseModel& model, const std::vector<ResolvedKey>& keys, const SynthOptions& o)
      : model(model), keys(keys), o(o), row_dt(model.frame_time()), out_dt(o.frame_time > 0 ? o.frame_time : row_dt) {
    for (const auto& k : keys) kx.push_back(k.x);
    r.keys = keys;
  }

  SynthResult run() {
    check();
    shape_path();
    if (o.source == Source::Captured) return synthesize_captured(model, keys, o, segs);
    step_times();
    place_frames();
    if (kind == PathKind::Confident) floor_along_curve();
    finish();
    return std::move(r);
  }

 private:
  static constexpr int kDense = 256;    // points per segment of a linear path
  static constexpr int kSteps = 1024;  // dense steps per segment for the retiming
  static constexpr double kKeyBlendSeconds = 0.25;  // a frame key's captured pose blended in and out

  const model::PoseModel& model;
  const std::vector<ResolvedKey>& keys;
  const SynthOptions& o;
  const double row_dt, out_dt;
  std::vector<Eigen::Vector2d> kx;
  SynthResult r;
  PathKind kind = PathKind::Linear;
  std::vector<Polyline> segs;
  std::optional<TrainingFeet> feet;
  std::optional<TempoField> tempo;
  std::vector<Eigen::Index> velocity_cols;
  Eigen::MatrixXd train_features;
  std::vector<Eigen::Vector2d> dense;
  std::vector<double> data_dt, need_dt, seg_need;
  double total_need = 0;
  std::vector<std::vector<double>> frame_lengths;  // arc length along segs[k] of each frame after its start
  std::vector<Eigen::Vector2d> path, straight;
  std::vector<double> frame_data_time;  // cumulative data time of each frame

  void check() const {
    model.require_motion("motion synthesis");
    if (keys.size() < 2) fail("synthesis needs at least two keys (a start and an end); got {}", keys.size());
    if (model.latent_dim() != 2)
      fail("synthesis needs a 2-D latent space; this model has {} latent dimension(s)", model.latent_dim());
    if (o.frames_per_segment < 0 || o.frames_per_segment > 100000)
      fail("--frames-per-segment must be between 1 and 100000 (got {})", o.frames_per_segment);
    if (o.path == PathKind::Confident && (o.grid < 8 || o.grid > 1024))
      fail("the confident path's grid must be between 8 and 1024 (got {})", o.grid);
    if (o.frame_time < 0 || !std::isfinite(o.frame_time) || (o.frame_time > 0 && o.frame_time < 1e-4))
      fail("the output frame time must be at least 0.0001 s (--fps at most 10000); got {}", o.frame_time);
    if (o.duration < 0 || !std::isfinite(o.duration)) fail("--duration must be a positive number of seconds (got {})", o.duration);
    if (!o.segment_seconds.empty() && o.segment_seconds.size() != 1 && o.segment_seconds.size() != keys.size() - 1)
      fail("--seconds: give one value for every segment or one per segment ({} segments); got {}", keys.size() - 1,
           o.segment_seconds.size());
    for (double v : o.segment_seconds)
      if (!(v > 0) || !std::isfinite(v)) fail("--seconds: every segment needs a positive duration (got {})", v);
  }

  void shape_path() {
    kind = o.path == PathKind::Linear && o.smooth ? PathKind::Spline : o.path;
    // 1. One dense polyline per segment, from key k to key k+1.
    if (kind == PathKind::Linear) {
      for (size_t k = 0; k + 1 < kx.size(); ++k) segs.push_back(resample({kx[k], kx[k + 1]}, kDense));
    } else if (kind == PathKind::Spline) {
      Spline sp(kx);
      for (size_t k = 0; k + 1 < kx.size(); ++k) segs.push_back(sp.piece(sp.t[k], sp.t[k + 1], 1024));
    } else if (kind == PathKind::Dynamics) {
      // Spline points every quarter second of rows or so, as for --continue.
      const int stride = std::max(1, static_cast<int>(std::lround(0.25 / row_dt)));
      DynamicsRoute route = dynamics_route(model, keys, stride);
      Spline sp(route.points);
      for (size_t k = 0; k + 1 < kx.size(); ++k)
        segs.push_back(sp.piece(sp.t[route.key_index[k]], sp.t[route.key_index[k + 1]], 1024));
      r.dynamics = std::move(route.segments);
    } else {
      segs = confident_segments();
    }
  }

  std::vector<Polyline> confident_segments() {
    Eigen::VectorXd th = model.height(model.latent());
    std::vector<double> tv(th.data(), th.data() + th.size());
    std::nth_element(tv.begin(), tv.begin() + static_cast<long>(tv.size() / 10), tv.end());
    double key_low = std::numeric_limits<double>::infinity();
    {
      Eigen::MatrixXd K(static_cast<Eigen::Index>(kx.size()), 2);
      for (size_t k = 0; k < kx.size(); ++k) K.row(static_cast<Eigen::Index>(k)) = kx[k].transpose();
      key_low = model.height(K).minCoeff();
    }
    r.height_floor = std::isnan(o.min_height)
                         ? std::min(tv[tv.size() / 10], key_low) - 0.05 * (th.maxCoeff() - th.minCoeff())
                         : o.min_height;
    // Two routes, each made one C² spline through its points and the keys:
    // (a) Dijkstra on the training points (TrainingGraph), (b) Dijkstra on
    // the grid of h, smoothed, with control points every 6 cells (closer,
    // down to 0.75 cells, where it would cross the floor).  The one with the
    // higher mean h along the curve is kept.
    struct Route {
      std::vector<Polyline> segs;
      double low = 0, mean = 0;
    };
    auto make_route = [&](const std::vector<Eigen::Vector2d>& ctrl, const std::vector<size_t>& key_index) {
      Route rt;
      Spline sp(ctrl);
      double sum = 0;
      size_t count = 0;
      rt.low = std::numeric_limits<double>::infinity();
      for (size_t k = 0; k + 1 < kx.size(); ++k) {
        rt.segs.push_back(sp.piece(sp.t[key_index[k]], sp.t[key_index[k + 1]], 1024));
        std::vector<double> h;
        rt.low = std::min(rt.low, min_height_on(model, rt.segs.back(), &h));
        for (double v : h) sum += v;
        count += h.size();
      }
      rt.mean = count ? sum / static_cast<double>(count) : 0.0;
      return rt;
    };
    std::vector<Eigen::Vector2d> gctrl{kx[0]};
    std::vector<size_t> gkeys{0};
    for (size_t k = 0; k + 1 < kx.size(); ++k) {
      Polyline p = TrainingGraph(model, kx[k], kx[k + 1], o.confidence, r.height_floor).path();
      for (size_t i = 1; i + 1 < p.size(); ++i)
        if ((p[i] - gctrl.back()).norm() > 1e-9) gctrl.push_back(p[i]);
      gctrl.push_back(kx[k + 1]);
      gkeys.push_back(gctrl.size() - 1);
    }
    Route best = make_route(gctrl, gkeys);
    ConfidenceGrid conf(model, o.grid, o.confidence);
    // Below the floor the cost grows steeply but stays graded, so a route
    // that must dip takes the shallowest valley.
    const double hspan = std::max(conf.h.maxCoeff() - conf.h.minCoeff(), 1e-12);
    for (int c = 0; c < conf.grid.cells(); ++c)
      if (conf.h(c) < r.height_floor) conf.penalty[static_cast<size_t>(c)] += 100.0 * (r.height_floor - conf.h(c)) / hspan;
    std::vector<Polyline> raw;
    for (size_t k = 0; k + 1 < kx.size(); ++k) {
      Polyline p = conf.path(kx[k], kx[k + 1]);
      p = resample(p, std::max(kDense, static_cast<int>(p.size()) * 4));
      smooth_inplace(p, o.smooth ? 400 : 120);  // the grid's staircase
      raw.push_back(std::move(p));
    }
    const double cell = std::max((conf.grid.box.x1 - conf.grid.box.x0), (conf.grid.box.y1 - conf.grid.box.y0)) / (o.grid - 1);
    for (double spacing : {6.0 * cell, 3.0 * cell, 1.5 * cell, 0.75 * cell}) {
      std::vector<Eigen::Vector2d> ctrl{kx[0]};
      std::vector<size_t> key_index{0};
      for (size_t k = 0; k < raw.size(); ++k) {
        double L = length(raw[k]);
        int inner = std::max(0, static_cast<int>(std::floor(L / spacing)) - 1);
        std::vector<double> at;
        for (int i = 1; i <= inner; ++i) at.push_back(L * i / (inner + 1));
        Polyline pts = at_lengths(raw[k], at);
        ctrl.insert(ctrl.end(), pts.begin(), pts.end());
        ctrl.push_back(kx[k + 1]);
        key_index.push_back(ctrl.size() - 1);
      }
      Route rt = make_route(ctrl, key_index);
      if (rt.mean > best.mean) best = std::move(rt);
      if (rt.low >= r.height_floor) break;
    }
    return std::move(best.segs);
  }

  // The GP mean between training points of a nearly noise-free model can
  // overshoot far beyond anything captured (root heights of tens of
  // metres): keep every feature within the training rows' range, widened by
  // 10% of it (velocities and the yaw rate: within the range itself).
  Eigen::MatrixXd features_at(const Eigen::MatrixXd& X, long* clamped) const {
    Eigen::MatrixXd F;
    model.predict(X, &F, nullptr);
    for (Eigen::Index c = 0; c < F.cols(); ++c) {
      bool vel = std::find(velocity_cols.begin(), velocity_cols.end(), c) != velocity_cols.end();
      double lo = train_features.col(c).minCoeff(), hi = train_features.col(c).maxCoeff(), pad = vel ? 0.0 : 0.1 * (hi - lo);
      if (clamped) *clamped += ((F.col(c).array() < lo - pad) || (F.col(c).array() > hi + pad)).count();
      F.col(c) = F.col(c).cwiseMax(lo - pad).cwiseMin(hi + pad);
    }
    return F;
  }
  // Velocity features are per second and decode integrates them over the
  // model's frame time: scale row i so it moves the root by v · data_dt(i).
  motion::FrameMatrix decode_timed(Eigen::MatrixXd F, const std::vector<double>& step_dt) const {
    for (Eigen::Index i = 0; i < F.rows(); ++i) {
      double dt = step_dt.empty() ? row_dt : step_dt[std::min<size_t>(static_cast<size_t>(i), step_dt.size() - 1)];
      for (Eigen::Index c : velocity_cols) F(i, c) *= dt / row_dt;
    }
    return model.encoding().decode(F, o.start);
  }
  static Eigen::MatrixXd to_matrix(const std::vector<Eigen::Vector2d>& v) {
    Eigen::MatrixXd M(static_cast<Eigen::Index>(v.size()), 2);
    for (size_t i = 0; i < v.size(); ++i) M.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
    return M;
  }

  void step_times() {
    // 2. Retiming (method.md §6.4).  Each segment is resampled densely and
    // decoded once at the data's tempo (every step lasting the time the
    // training clips near it take for that latent distance); each step then
    // lasts at least as long as keeps every joint under the training clips'
    // p99 speed and the root under their largest turn rate.  Frames are spread
    // evenly in that time, so the motion is a time warp of the data-tempo
    // motion: the root travels v(x) × data time per step, consistent with the
    // limbs, whatever the timing asks for.
    feet.emplace(model);
    if (uses_data_tempo(o) && !TempoField::possible(model)) fail("--tempo data needs training clips of at least two frames");
    if (TempoField::possible(model)) tempo.emplace(model);
    for (auto& p : segs) p = resample(p, kSteps);
    std::vector<std::string> feature_names = model.encoding().feature_names();
    for (size_t c = 0; c < feature_names.size(); ++c)
      if (feature_names[c].starts_with("root.v") || feature_names[c] == "root.yaw_rate")
        velocity_cols.push_back(static_cast<Eigen::Index>(c));
    model.predict(model.latent(), &train_features, nullptr);
    // The dense profile: data time and the time the limits need, per step.
    dense = {kx[0]};
    for (const auto& p : segs) dense.insert(dense.end(), p.begin() + 1, p.end());
    const size_t nsteps = dense.size() - 1;
    data_dt.assign(nsteps, 0.0);
    need_dt.assign(nsteps, 0.0);
    const double median_step = tempo ? tempo->median : std::max(length(dense) / static_cast<double>(nsteps), 1e-9);
    for (size_t i = 0; i < nsteps; ++i) {
      double ds = (dense[i + 1] - dense[i]).norm();
      double speed = tempo ? tempo->at(0.5 * (dense[i] + dense[i + 1])) : median_step;
      data_dt[i] = ds / speed * row_dt;
    }
    // The limit is the fastest-joint p99 of the clips this path passes
    // through where that is lower than the library's: a walk between two
    // walk frames moves at a walk's pace, not at the jump's in the same
    // library (the samples' walk ran 17x its capture).
    r.speed_limit = std::min(feet->speed_limit,
                             fastest_joint_p99(pick_clips(feet->captured, clips_along(model, to_matrix(dense))), feet->figure.root));
    r.turn_limit = feet->turn_limit;
    {
      motion::Clip dc;
      dc.skeleton = model.skeleton();
      dc.frame_time = row_dt;
      dc.frames = decode_timed(features_at(to_matrix(dense), nullptr), data_dt);
      motion::Track tr = motion::make_track(dc, feet->figure.root);
      if (o.foot_lock && !feet->figure.legs.empty()) {
        // The root as the output will have it: anchored to the feet in contact.
        motion::anchor_root_to_contacts(dc, feet->figure, feet->contacts_at(model, dense, tr));
        tr = motion::make_track(dc, feet->figure.root);
      }
      for (size_t i = 0; i < nsteps; ++i) {
        double disp = 0;
        for (size_t j = 0; j < tr.position[i].size(); ++j) disp = std::max(disp, (tr.position[i + 1][j] - tr.position[i][j]).norm());
        Eigen::AngleAxisd turn(tr.root_rotation[i].transpose() * tr.root_rotation[i + 1]);
        double deg = std::abs(turn.angle()) * 180.0 / M_PI;
        need_dt[i] = std::max({data_dt[i], disp / r.speed_limit, deg / feet->turn_limit});
      }
    }
    seg_need.assign(segs.size(), 0.0);
    for (size_t k = 0; k < segs.size(); ++k)
      for (size_t i = k * kSteps; i < (k + 1) * kSteps; ++i) seg_need[k] += need_dt[i];
    total_need = std::accumulate(seg_need.begin(), seg_need.end(), 0.0);
    for (const auto& p : segs) r.latent_length += length(p);
  }

  void place_frames() {
    // Frames per segment, and where they fall (evenly in the needed time).
    path = {kx[0]};
    frame_data_time = {0.0};
    std::vector<int> seg_frames;
    r.key_frames.push_back(0);
    double data_acc = 0;
    for (size_t k = 0; k < segs.size(); ++k) {
      const Polyline& p = segs[k];
      std::vector<double> s(p.size(), 0.0), tau(p.size(), 0.0), dtime(p.size(), 0.0);
      for (size_t i = 1; i < p.size(); ++i) {
        s[i] = s[i - 1] + (p[i] - p[i - 1]).norm();
        tau[i] = tau[i - 1] + need_dt[k * kSteps + i - 1];
        dtime[i] = dtime[i - 1] + data_dt[k * kSteps + i - 1];
      }
      int n = o.frames_per_segment;
      double seconds = -1;
      if (!o.segment_seconds.empty()) seconds = o.segment_seconds[o.segment_seconds.size() == 1 ? 0 : k];
      else if (o.duration > 0) seconds = o.duration * (total_need > 0 ? seg_need[k] / total_need : 1.0 / static_cast<double>(segs.size()));
      if (uses_data_tempo(o)) seconds = seg_need[k];
      if (seconds > 0) {
        if (seconds / out_dt > 100000) fail("{:.4g} s at {:.4g} s per frame is too many frames", seconds, out_dt);
        n = std::max(1, static_cast<int>(std::lround(seconds / out_dt)));
      }
      r.segment_asked_seconds.push_back(n * out_dt);
      // Faster than the training clips allow: slowed to what it needs.
      const bool slow = !uses_data_tempo(o) && !o.exact_timing && seg_need[k] > n * out_dt * (1 + 1e-9);
      if (slow && seg_need[k] / out_dt > 100000)
        fail("segment {} needs {:.4g} s at {:.4g} s per frame: too many frames", k + 1, seg_need[k], out_dt);
      if (slow) n = std::max(n, static_cast<int>(std::ceil(seg_need[k] / out_dt - 1e-9)));
      r.slowed.push_back(slow);
      seg_frames.push_back(n);
      r.segment_need_seconds.push_back(seg_need[k]);
      r.segment_seconds.push_back(n * out_dt);
      std::vector<double> at;
      for (int f = 1; f <= n; ++f) {
        double t = tau.back() * f / n;
        auto it = std::lower_bound(tau.begin(), tau.end(), t);
        size_t i = std::clamp<size_t>(static_cast<size_t>(it - tau.begin()), 1, tau.size() - 1);
        double span = tau[i] - tau[i - 1];
        double fr = span > 0 ? std::clamp((t - tau[i - 1]) / span, 0.0, 1.0) : 1.0;
        at.push_back(s[i - 1] + fr * (s[i] - s[i - 1]));
        frame_data_time.push_back(data_acc + dtime[i - 1] + fr * (dtime[i] - dtime[i - 1]));
      }
      data_acc += dtime.back();
      Polyline pts = at_lengths(p, at);
      pts.back() = kx[k + 1];  // the key itself, exactly
      path.insert(path.end(), pts.begin(), pts.end());
      r.key_frames.push_back(static_cast<int>(path.size()) - 1);
      frame_lengths.push_back(std::move(at));
    }
    r.over_range = 0;
    for (size_t k = 0; k < segs.size(); ++k)
      r.over_range = std::max(r.over_range, r.segment_need_seconds[k] / r.segment_asked_seconds[k]);
    // The straight segments at the same fractions of each segment, for comparison.
    straight = {kx[0]};
    for (size_t k = 0; k + 1 < kx.size(); ++k) {
      const double L = std::max(length(segs[k]), 1e-300);
      for (double a : frame_lengths[k]) straight.push_back(kx[k] + (kx[k + 1] - kx[k]) * std::clamp(a / L, 0.0, 1.0));
    }
  }

  void floor_along_curve() {
    // The floor along the whole curve: 16 points per frame.
    if (kind == PathKind::Confident) {
      r.min_path_height = std::numeric_limits<double>::infinity();
      for (size_t k = 0; k < segs.size(); ++k) {
        const auto& at = frame_lengths[k];
        std::vector<double> s;
        double prev = 0;
        for (double a : at) {
          for (int i = 0; i < 16; ++i) s.push_back(prev + (a - prev) * i / 16.0);
          prev = a;
        }
        s.push_back(prev);
        std::vector<double> h;
        r.min_path_height = std::min(r.min_path_height, min_height_on(model, at_lengths(segs[k], s), &h));
        const double f0 = r.key_frames[k];
        for (size_t i = 0; i < h.size(); ++i) {
          if (h[i] >= r.height_floor) continue;
          double f = f0 + static_cast<double>(i) / 16.0;
          if (!r.below_floor.empty() && f - r.below_floor.back().second <= 1.0 / 16.0 + 1e-9) r.below_floor.back().second = f;
          else r.below_floor.push_back({f, f});
        }
      }
    }
  }

  void finish() {
    // 3. Heights, poses, the clip.
    r.path = to_matrix(path);
    r.height = model.height(r.path);
    r.mean_height = r.height.mean();
    r.straight_mean_height = model.height(to_matrix(straight)).mean();
    r.tempo = path.size() > 1 ? r.latent_length / static_cast<double>(path.size() - 1) : 0.0;
    std::vector<double> frame_dt;
    for (size_t f = 0; f + 1 < frame_data_time.size(); ++f) frame_dt.push_back(frame_data_time[f + 1] - frame_data_time[f]);
    r.clip.name = "synth";
    r.clip.skeleton = model.skeleton();
    r.clip.frame_time = out_dt;
    Eigen::MatrixXd F = features_at(r.path, &r.clamped_values);
    blend_in_frame_keys(model, keys, r.key_frames, velocity_cols, out_dt, kKeyBlendSeconds, F);
    r.clip.frames = decode_timed(std::move(F), frame_dt);

    // 4. Feet: contacts from the training rows nearest in latent space, lock and clamp.
    r.key_change.assign(keys.size(), 0.0);
    r.key_locked.assign(keys.size(), false);
    if (o.foot_lock && !feet->figure.legs.empty()) {
      std::vector<std::vector<bool>> contact = feet->contacts_at(model, path, motion::make_track(r.clip, feet->figure.root), true);
      r.root_anchor_shift = motion::anchor_root_to_contacts(r.clip, feet->figure, contact);
      motion::FootLockOptions fo;
      // Frame keys keep their captured pose (method.md §6.5): a lock across
      // one holds the foot where the frame has it, and every correction
      // fades out before it.  Other keys are f(x), whose feet slide: the
      // lock may move their legs, and says by how much (key_change).
      for (size_t k = 0; k < keys.size(); ++k)
        if (keys[k].spec.kind == KeySpec::Kind::Frame) fo.pinned.push_back(r.key_frames[k]);
      r.lock = motion::apply_foot_lock(r.clip, feet->figure, feet->floor, contact, fo);
      r.foot_lock = true;
      for (size_t k = 0; k < keys.size(); ++k) {
        r.key_change[k] = r.lock.frame_change[static_cast<size_t>(r.key_frames[k])];
        r.key_locked[k] = r.key_change[k] > 0;
      }
    }
    r.source = Source::Model;
    const std::vector<int> along = clips_along(model, r.path);
    r.metrics = motion::compare_motion(r.clip, pick_clips(feet->captured, along));
    for (int c : along) r.reference_clips.push_back(model.segments()[static_cast<size_t>(c)].name);
  }
};

}  // namespace

SynthResult synthesize(const model::PoseModel& model, const std::vector<ResolvedKey>& keys,
                       const SynthOptions& o) {
  SynthResult r = Synthesis(model, keys, o).run();
  check_frames_finite(r.clip);
  return r;
}

}  // namespace posemap::synth
