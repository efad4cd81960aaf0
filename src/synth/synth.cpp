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
#include "model/pose_source.h"
#include "maps/latent_picture.h"
#include "maps/parts.h"
#include "maps/pictures.h"

namespace posemap::synth {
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

using Polyline = std::vector<Eigen::Vector2d>;

double length(const Polyline& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

// Points along a polyline at arc lengths `s` (ascending, within [0, length]).
Polyline at_lengths(const Polyline& p, const std::vector<double>& s) {
  Polyline out;
  out.reserve(s.size());
  size_t seg = 1;
  double acc = 0;
  for (double t : s) {
    while (seg < p.size() - 1 && acc + (p[seg] - p[seg - 1]).norm() < t) {
      acc += (p[seg] - p[seg - 1]).norm();
      ++seg;
    }
    if (p.size() == 1) {
      out.push_back(p[0]);
      continue;
    }
    double l = (p[seg] - p[seg - 1]).norm();
    double f = l > 0 ? std::clamp((t - acc) / l, 0.0, 1.0) : 1.0;
    out.push_back(p[seg - 1] + f * (p[seg] - p[seg - 1]));
  }
  return out;
}

// Dense, evenly spaced copy (n+1 points) of a polyline.
Polyline resample(const Polyline& p, int n) {
  double L = length(p);
  std::vector<double> s(static_cast<size_t>(n + 1));
  for (int i = 0; i <= n; ++i) s[static_cast<size_t>(i)] = L * i / n;
  Polyline out = at_lengths(p, s);
  out.front() = p.front();
  out.back() = p.back();
  return out;
}

// Laplacian smoothing with both ends pinned (keys stay exact).
void smooth_inplace(Polyline& p, int iterations) {
  if (p.size() < 3) return;
  Polyline q = p;
  for (int it = 0; it < iterations; ++it) {
    for (size_t i = 1; i + 1 < p.size(); ++i) q[i] = 0.5 * p[i] + 0.25 * (p[i - 1] + p[i + 1]);
    std::swap(p, q);
    q.front() = p.front();
    q.back() = p.back();
  }
}

// A natural cubic spline through points, parameterised by chord length
// (C² everywhere, zero curvature at the ends).
struct Spline {
  std::vector<double> t;
  std::vector<Eigen::Vector2d> p, m;  // points and second derivatives

  explicit Spline(std::vector<Eigen::Vector2d> pts) : p(std::move(pts)) {
    const size_t n = p.size();
    t.assign(n, 0.0);
    for (size_t i = 1; i < n; ++i) t[i] = t[i - 1] + std::max((p[i] - p[i - 1]).norm(), 1e-12);
    m.assign(n, Eigen::Vector2d::Zero());
    if (n < 3) return;
    // Tridiagonal system for the second derivatives (Thomas algorithm).
    std::vector<double> c(n, 0.0);
    std::vector<Eigen::Vector2d> d(n, Eigen::Vector2d::Zero());
    for (size_t i = 1; i + 1 < n; ++i) {
      double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
      double a = h0 / 6, b = (h0 + h1) / 3, cc = h1 / 6;
      Eigen::Vector2d r = (p[i + 1] - p[i]) / h1 - (p[i] - p[i - 1]) / h0;
      double den = b - a * c[i - 1];
      c[i] = cc / den;
      d[i] = (r - a * d[i - 1]) / den;
    }
    for (size_t i = n - 2; i >= 1; --i) {
      m[i] = d[i] - c[i] * m[i + 1];
      if (i == 1) break;
    }
  }
  Eigen::Vector2d at(double u) const {
    if (p.size() == 1) return p[0];
    size_t i = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), u) - t.begin());
    i = std::clamp<size_t>(i, 1, t.size() - 1);
    double h = t[i] - t[i - 1], a = (t[i] - u) / h, b = (u - t[i - 1]) / h;
    return a * p[i - 1] + b * p[i] + ((a * a * a - a) * m[i - 1] + (b * b * b - b) * m[i]) * (h * h / 6);
  }
  // n+1 points from parameter u0 to u1.
  Polyline piece(double u0, double u1, int n) const {
    Polyline out;
    for (int i = 0; i <= n; ++i) out.push_back(at(u0 + (u1 - u0) * i / n));
    return out;
  }
};

// The height field and Dijkstra on it, for confident paths.
struct ConfidenceGrid {
  maps::Grid grid;
  Eigen::VectorXd h;
  std::vector<double> penalty;  // per cell: 1 + λ·(h_max − h)/(h_max − h_min)

  ConfidenceGrid(const model::PoseModel& model, int size, double lambda) {
    maps::LatentField field = maps::compute_latent_field(model, size, 0.1);  // tiled h(x), gp/grid_predict.h
    grid = field.grid;
    h = field.height;
    double lo = h.minCoeff(), hi = h.maxCoeff();
    penalty.resize(static_cast<size_t>(grid.cells()));
    for (int c = 0; c < grid.cells(); ++c) {
      double low = hi > lo ? (hi - h(c)) / (hi - lo) : 0.0;
      penalty[static_cast<size_t>(c)] = 1.0 + lambda * low;
    }
  }

  Polyline path(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    const int G = grid.size, n = grid.cells();
    int s = grid.nearest_cell(a), t = grid.nearest_cell(b);
    std::vector<double> dist(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
    std::vector<int> prev(static_cast<size_t>(n), -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    dist[static_cast<size_t>(s)] = 0;
    queue.push({0.0, s});
    const double dx = (grid.box.x1 - grid.box.x0) / (G - 1), dy = (grid.box.y1 - grid.box.y0) / (G - 1);
    while (!queue.empty()) {
      auto [d, c] = queue.top();
      queue.pop();
      if (d > dist[static_cast<size_t>(c)]) continue;
      if (c == t) break;
      int cx = c % G, cy = c / G;
      for (int oy = -1; oy <= 1; ++oy)
        for (int ox = -1; ox <= 1; ++ox) {
          if (!ox && !oy) continue;
          int nx = cx + ox, ny = cy + oy;
          if (nx < 0 || ny < 0 || nx >= G || ny >= G) continue;
          int m = ny * G + nx;
          double len = std::hypot(ox * dx, oy * dy);
          double w = len * 0.5 * (penalty[static_cast<size_t>(c)] + penalty[static_cast<size_t>(m)]);
          if (d + w < dist[static_cast<size_t>(m)]) {
            dist[static_cast<size_t>(m)] = d + w;
            prev[static_cast<size_t>(m)] = c;
            queue.push({d + w, m});
          }
        }
    }
    std::vector<int> cells;
    for (int c = t; c >= 0; c = prev[static_cast<size_t>(c)]) {
      cells.push_back(c);
      if (c == s) break;
    }
    std::reverse(cells.begin(), cells.end());
    Polyline p;
    p.push_back(a);
    for (size_t i = 1; i + 1 < cells.size(); ++i) p.push_back(grid.point(cells[i]));
    p.push_back(b);
    return p;
  }
};

// Confident paths on the training points: nodes are the training latent
// points and the segment's two keys; edges join consecutive frames of a clip
// and each node to its 6 nearest nodes; an edge costs its length × (1 + λ ×
// how low h is at its midpoint + 100 × how far below the floor it is, both
// as fractions of the h range).  The GP mean is trustworthy near the training points, and the
// training trajectories are where the motion is known to be smooth.
struct TrainingGraph {
  std::vector<Eigen::Vector2d> node;
  std::vector<std::vector<std::pair<int, double>>> edges;
  int n_train = 0;

  TrainingGraph(const model::PoseModel& model, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double lambda,
                double floor) {
    const Eigen::MatrixXd& X = model.latent();
    n_train = static_cast<int>(X.rows());
    for (int i = 0; i < n_train; ++i) node.push_back(X.row(i).head<2>().transpose());
    node.push_back(a);
    node.push_back(b);
    const int n = static_cast<int>(node.size());
    std::vector<std::pair<int, int>> pairs;
    for (const auto& seg : model.segments())
      for (int i = seg.first_row; i + 1 < seg.first_row + seg.rows; ++i) pairs.push_back({i, i + 1});
    constexpr int kNear = 6;
    for (int i = 0; i < n; ++i) {
      std::vector<std::pair<double, int>> d;
      for (int j = 0; j < n; ++j)
        if (j != i) d.push_back({(node[static_cast<size_t>(i)] - node[static_cast<size_t>(j)]).squaredNorm(), j});
      int k = std::min<int>(kNear, static_cast<int>(d.size()));
      std::partial_sort(d.begin(), d.begin() + k, d.end());
      for (int t = 0; t < k; ++t) pairs.push_back({i, d[static_cast<size_t>(t)].second});
    }
    Eigen::MatrixXd mid(static_cast<Eigen::Index>(pairs.size()), 2);
    for (size_t e = 0; e < pairs.size(); ++e)
      mid.row(static_cast<Eigen::Index>(e)) =
          0.5 * (node[static_cast<size_t>(pairs[e].first)] + node[static_cast<size_t>(pairs[e].second)]).transpose();
    Eigen::VectorXd h = model.height(mid);
    double hi = h.maxCoeff(), lo = h.minCoeff();
    edges.resize(static_cast<size_t>(n));
    for (size_t e = 0; e < pairs.size(); ++e) {
      auto [i, j] = pairs[e];
      double len = (node[static_cast<size_t>(i)] - node[static_cast<size_t>(j)]).norm();
      double low = hi > lo ? (hi - h(static_cast<Eigen::Index>(e))) / (hi - lo) : 0.0;
      double below = std::max(0.0, floor - h(static_cast<Eigen::Index>(e))) / std::max(hi - lo, 1e-12);
      double w = len * (1.0 + lambda * low + 100.0 * below);
      edges[static_cast<size_t>(i)].push_back({j, w});
      edges[static_cast<size_t>(j)].push_back({i, w});
    }
  }

  // The node points from key a to key b (both included).
  Polyline path() const {
    const int n = static_cast<int>(node.size()), s = n - 2, t = n - 1;
    std::vector<double> dist(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
    std::vector<int> prev(static_cast<size_t>(n), -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    dist[static_cast<size_t>(s)] = 0;
    queue.push({0.0, s});
    while (!queue.empty()) {
      auto [d, c] = queue.top();
      queue.pop();
      if (d > dist[static_cast<size_t>(c)]) continue;
      if (c == t) break;
      for (auto [m, w] : edges[static_cast<size_t>(c)])
        if (d + w < dist[static_cast<size_t>(m)]) {
          dist[static_cast<size_t>(m)] = d + w;
          prev[static_cast<size_t>(m)] = c;
          queue.push({d + w, m});
        }
    }
    Polyline p;
    if (prev[static_cast<size_t>(t)] < 0) return {node[static_cast<size_t>(s)], node[static_cast<size_t>(t)]};
    for (int c = t; c >= 0; c = prev[static_cast<size_t>(c)]) {
      p.push_back(node[static_cast<size_t>(c)]);
      if (c == s) break;
    }
    std::reverse(p.begin(), p.end());
    return p;
  }
};

// Latent steps of the training clips, for --tempo data.
struct TempoField {
  std::vector<Eigen::Vector2d> mid;
  std::vector<double> step;
  double median = 0.0;
  double gamma = 1.0;

  static bool possible(const model::PoseModel& model) {
    for (const auto& s : model.segments())
      if (s.rows > 1) return true;
    return false;
  }

  explicit TempoField(const model::PoseModel& model) {
    const Eigen::MatrixXd& X = model.latent();
    gamma = model.gp().gamma();
    for (const auto& s : model.segments())
      for (int i = s.first_row; i + 1 < s.first_row + s.rows; ++i) {
        Eigen::Vector2d a = X.row(i).head<2>().transpose(), b = X.row(i + 1).head<2>().transpose();
        mid.push_back(0.5 * (a + b));
        step.push_back((b - a).norm());
      }
    if (step.empty()) fail("--tempo data needs training clips of at least two frames");
    std::vector<double> v = step;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    median = v[v.size() / 2];
    if (!(median > 0)) median = 1e-3;
  }

  double at(const Eigen::Vector2d& x) const {
    // A small weight on the overall median keeps far-away points sane.
    double ws = 1e-3, s = 1e-3 * median;
    for (size_t i = 0; i < mid.size(); ++i) {
      double w = std::exp(-0.5 * gamma * (x - mid[i]).squaredNorm());
      ws += w;
      s += w * step[i];
    }
    return std::max(s / ws, 1e-6);
  }
};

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

PathKind parse_path_kind(std::string_view text) {
  if (text == "linear") return PathKind::Linear;
  if (text == "spline") return PathKind::Spline;
  if (text == "confident") return PathKind::Confident;
  fail("unknown path '{}' (expected linear, spline or confident)", text);
}

std::string path_kind_name(PathKind kind) {
  switch (kind) {
    case PathKind::Linear: return "linear";
    case PathKind::Spline: return "spline";
    case PathKind::Confident: return "confident";
  }
  return "linear";
}

double latent_speed_near(const model::PoseModel& model, const Eigen::Vector2d& x) {
  return TempoField(model).at(x);
}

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

double source_frame_time(const model::PoseModel& model) {
  int step = model.segments().empty() ? 1 : std::max(1, model.segments().front().step);
  return model.frame_time() / step;
}

namespace {

// Foot contacts of the training rows, carried to latent points by kernel
// weights (eq. (3) without α): p_l(x) = Σ w_i c_il / Σ w_i.
struct TrainingFeet {
  motion::Figure figure;
  double floor = 0.0;
  std::vector<Eigen::VectorXd> contact;  // per leg, per training row: 0 or 1
  std::vector<motion::Clip> clips;
  // The retiming limits (method.md §6.4): the reconstruction's joint speed
  // p95 (units/s) and 0.9 × its largest root turn rate (degrees/s).
  double speed_limit = std::numeric_limits<double>::infinity();
  double turn_limit = std::numeric_limits<double>::infinity();

  // Contacts along latent points whose decoded poses are `pre`: a leg is in
  // contact where the kernel-weighted contact of the training rows exceeds
  // 1/2 and its foot is within 0.15 leg lengths of the floor.
  // With `detected`, a foot the metrics' own rule finds in contact on `pre`
  // (low and slow, motion/metrics.h) counts too, so no foot slides where the
  // figures look for contact.
  std::vector<std::vector<bool>> contacts_at(const model::PoseModel& model, const std::vector<Eigen::Vector2d>& points,
                                             const motion::Track& pre, bool detected = false) const {
    std::vector<std::vector<bool>> seen;
    if (detected) seen = motion::detect_contacts(pre, figure, floor);
    const Eigen::MatrixXd& X = model.latent();
    const double g = model.gp().gamma();
    std::vector<std::vector<bool>> c(figure.legs.size(), std::vector<bool>(points.size(), false));
    for (size_t f = 0; f < points.size(); ++f) {
      Eigen::VectorXd w = ((X.rowwise() - points[f].transpose()).rowwise().squaredNorm() * (-0.5 * g)).array().exp();
      double sw = w.sum();
      if (!(sw > 1e-12)) continue;
      for (size_t l = 0; l < c.size(); ++l) {
        double p = w.dot(contact[l]) / sw;
        double low = std::numeric_limits<double>::infinity();
        for (int j : figure.legs[l].foot) low = std::min(low, pre.position[f][static_cast<size_t>(j)][figure.up_axis]);
        c[l][f] = (p > 0.5 || (detected && seen[l][f])) && low - floor < 0.15 * figure.leg_length;
      }
    }
    return c;
  }

  explicit TrainingFeet(const model::PoseModel& model) : clips(training_reconstruction(model)) {
    std::vector<const motion::Clip*> ptr;
    for (const auto& c : clips) ptr.push_back(&c);
    figure = motion::analyse_figure(ptr);
    std::vector<motion::Track> tracks;
    // The floor: the 2nd percentile of the frames' lowest foot points, not
    // the lowest: where the GP fits its rows loosely the reconstruction's
    // feet dip below the captured floor now and then.
    std::vector<double> lows;
    for (const auto& c : clips) {
      tracks.push_back(motion::make_track(c, figure.root));
      for (const auto& p : tracks.back().position) {
        double lo = std::numeric_limits<double>::infinity();
        for (const auto& l : figure.legs)
          for (int j : l.foot) lo = std::min(lo, p[static_cast<size_t>(j)][figure.up_axis]);
        if (std::isfinite(lo)) lows.push_back(lo);
      }
    }
    floor = 0.0;
    if (!lows.empty()) {
      auto k = static_cast<size_t>(0.02 * static_cast<double>(lows.size() - 1));
      std::nth_element(lows.begin(), lows.begin() + static_cast<long>(k), lows.end());
      floor = lows[k];
    }
    contact.assign(figure.legs.size(), Eigen::VectorXd::Zero(model.latent().rows()));
    for (size_t s = 0; s < clips.size(); ++s) {
      auto c = motion::detect_contacts(tracks[s], figure, floor);
      for (size_t l = 0; l < c.size(); ++l)
        for (size_t f = 0; f < c[l].size(); ++f)
          contact[l](model.segments()[s].first_row + static_cast<int>(f)) = c[l][f] ? 1.0 : 0.0;
    }
    std::vector<motion::Track> moving;
    for (const auto& t : tracks)
      if (t.frames() > 1) moving.push_back(t);
    if (!moving.empty()) {
      const motion::Skeleton& sk = model.skeleton();
      motion::MotionMetrics m = motion::measure_tracks(
          moving, sk, figure, floor, motion::bone_lengths(moving, static_cast<int>(sk.joints.size()), sk));
      // p95 rather than p99: where the GP fits its rows loosely (repeated
      // poses at different heights, as in the ladder sample) the
      // reconstruction's fastest frames are faster than the capture.
      std::vector<double> v;
      for (const auto& t : moving)
        for (int f = 0; f + 1 < t.frames(); ++f)
          for (size_t j = 0; j < t.position[static_cast<size_t>(f)].size(); ++j)
            v.push_back((t.position[static_cast<size_t>(f + 1)][j] - t.position[static_cast<size_t>(f)][j]).norm() / t.frame_time);
      std::nth_element(v.begin(), v.begin() + static_cast<long>(0.95 * static_cast<double>(v.size() - 1)), v.end());
      double p95 = v[static_cast<size_t>(0.95 * static_cast<double>(v.size() - 1))];
      if (p95 > 0) speed_limit = p95;
      if (m.root_turn_rate_max > 0) turn_limit = 0.9 * m.root_turn_rate_max;
    }
  }
};

// Dense points of a segment's polyline and their heights, for the floor check.
double min_height_on(const model::PoseModel& model, const Polyline& p, std::vector<double>* h) {
  Eigen::MatrixXd X(static_cast<Eigen::Index>(p.size()), 2);
  for (size_t i = 0; i < p.size(); ++i) X.row(static_cast<Eigen::Index>(i)) = p[i].transpose();
  Eigen::VectorXd v = model.height(X);
  if (h) h->assign(v.data(), v.data() + v.size());
  return v.minCoeff();
}

}  // namespace

SynthResult synthesize(const model::PoseModel& model, const std::vector<ResolvedKey>& keys,
                       const SynthOptions& o) {
  model.require_motion("motion synthesis");
  if (keys.size() < 2) fail("synthesis needs at least two keys (a start and an end); got {}", keys.size());
  if (model.latent_dim() != 2)
    fail("synthesis needs a 2-D latent space; this model has {} latent dimension(s)", model.latent_dim());
  const bool timed = !o.segment_seconds.empty() || o.duration > 0;
  if (!o.tempo_data && !timed && (o.frames_per_segment < 1 || o.frames_per_segment > 100000))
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
  const double row_dt = model.frame_time();
  const double out_dt = o.frame_time > 0 ? o.frame_time : row_dt;
  std::vector<Eigen::Vector2d> kx;
  for (const auto& k : keys) kx.push_back(k.x);
  SynthResult r;
  r.keys = keys;

  // 1. One dense polyline per segment, from key k to key k+1.
  constexpr int kDense = 256;
  const PathKind kind = o.path == PathKind::Linear && o.smooth ? PathKind::Spline : o.path;
  std::vector<Polyline> segs;
  if (kind == PathKind::Linear) {
    for (size_t k = 0; k + 1 < kx.size(); ++k) segs.push_back(resample({kx[k], kx[k + 1]}, kDense));
  } else if (kind == PathKind::Spline) {
    Spline sp(kx);
    for (size_t k = 0; k + 1 < kx.size(); ++k) segs.push_back(sp.piece(sp.t[k], sp.t[k + 1], 1024));
  } else {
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
    segs = std::move(best.segs);
  }

  // 2. Retiming (method.md §6.4).  Each segment is resampled densely and
  // decoded once at the data's tempo (every step lasting the time the
  // training clips near it take for that latent distance); each step then
  // lasts at least as long as keeps every joint under the training clips'
  // p99 speed and the root under their largest turn rate.  Frames are spread
  // evenly in that time, so the motion is a time warp of the data-tempo
  // motion: the root travels v(x) × data time per step, consistent with the
  // limbs, whatever the timing asks for.
  TrainingFeet feet(model);
  if (o.tempo_data && !TempoField::possible(model)) fail("--tempo data needs training clips of at least two frames");
  std::optional<TempoField> tempo;
  if (TempoField::possible(model)) tempo.emplace(model);
  constexpr int kSteps = 1024;  // dense steps per segment
  for (auto& p : segs) p = resample(p, kSteps);
  std::vector<std::string> feature_names = model.encoding().feature_names();
  std::vector<Eigen::Index> velocity_cols;
  for (size_t c = 0; c < feature_names.size(); ++c)
    if (feature_names[c].starts_with("root.v") || feature_names[c] == "root.yaw_rate")
      velocity_cols.push_back(static_cast<Eigen::Index>(c));
  Eigen::MatrixXd train_features;
  model.predict(model.latent(), &train_features, nullptr);
  // The GP mean between training points of a nearly noise-free model can
  // overshoot far beyond anything captured (root heights of tens of
  // metres): keep every feature within the training rows' range, widened by
  // 10% of it (velocities and the yaw rate: within the range itself).
  auto features_at = [&](const Eigen::MatrixXd& X, long* clamped) {
    Eigen::MatrixXd F;
    model.predict(X, &F, nullptr);
    for (Eigen::Index c = 0; c < F.cols(); ++c) {
      bool vel = std::find(velocity_cols.begin(), velocity_cols.end(), c) != velocity_cols.end();
      double lo = train_features.col(c).minCoeff(), hi = train_features.col(c).maxCoeff(), pad = vel ? 0.0 : 0.1 * (hi - lo);
      if (clamped) *clamped += ((F.col(c).array() < lo - pad) || (F.col(c).array() > hi + pad)).count();
      F.col(c) = F.col(c).cwiseMax(lo - pad).cwiseMin(hi + pad);
    }
    return F;
  };
  // Velocity features are per second and decode integrates them over the
  // model's frame time: scale row i so it moves the root by v · data_dt(i).
  auto decode_timed = [&](Eigen::MatrixXd F, const std::vector<double>& data_dt) {
    for (Eigen::Index i = 0; i < F.rows(); ++i) {
      double dt = data_dt.empty() ? row_dt : data_dt[std::min<size_t>(static_cast<size_t>(i), data_dt.size() - 1)];
      for (Eigen::Index c : velocity_cols) F(i, c) *= dt / row_dt;
    }
    return model.encoding().decode(F, o.start);
  };
  auto to_matrix = [](const std::vector<Eigen::Vector2d>& v) {
    Eigen::MatrixXd M(static_cast<Eigen::Index>(v.size()), 2);
    for (size_t i = 0; i < v.size(); ++i) M.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
    return M;
  };
  // The dense profile: data time and the time the limits need, per step.
  std::vector<Eigen::Vector2d> dense{kx[0]};
  for (const auto& p : segs) dense.insert(dense.end(), p.begin() + 1, p.end());
  const size_t nsteps = dense.size() - 1;
  std::vector<double> data_dt(nsteps), need_dt(nsteps);
  const double median_step = tempo ? tempo->median : std::max(length(dense) / static_cast<double>(nsteps), 1e-9);
  for (size_t i = 0; i < nsteps; ++i) {
    double ds = (dense[i + 1] - dense[i]).norm();
    double speed = tempo ? tempo->at(0.5 * (dense[i] + dense[i + 1])) : median_step;
    data_dt[i] = ds / speed * row_dt;
  }
  r.speed_limit = feet.speed_limit;
  r.turn_limit = feet.turn_limit;
  {
    motion::Clip dc;
    dc.skeleton = model.skeleton();
    dc.frame_time = row_dt;
    dc.frames = decode_timed(features_at(to_matrix(dense), nullptr), data_dt);
    motion::Track tr = motion::make_track(dc, feet.figure.root);
    if (o.foot_lock && !feet.figure.legs.empty()) {
      // The root as the output will have it: anchored to the feet in contact.
      motion::anchor_root_to_contacts(dc, feet.figure, feet.contacts_at(model, dense, tr));
      tr = motion::make_track(dc, feet.figure.root);
    }
    for (size_t i = 0; i < nsteps; ++i) {
      double disp = 0;
      for (size_t j = 0; j < tr.position[i].size(); ++j) disp = std::max(disp, (tr.position[i + 1][j] - tr.position[i][j]).norm());
      Eigen::AngleAxisd turn(tr.root_rotation[i].transpose() * tr.root_rotation[i + 1]);
      double deg = std::abs(turn.angle()) * 180.0 / M_PI;
      need_dt[i] = std::max({data_dt[i], disp / feet.speed_limit, deg / feet.turn_limit});
    }
  }
  std::vector<double> seg_need(segs.size(), 0.0);
  for (size_t k = 0; k < segs.size(); ++k)
    for (size_t i = k * kSteps; i < (k + 1) * kSteps; ++i) seg_need[k] += need_dt[i];
  const double total_need = std::accumulate(seg_need.begin(), seg_need.end(), 0.0);
  for (const auto& p : segs) r.latent_length += length(p);

  // Frames per segment, and where they fall (evenly in the needed time).
  std::vector<std::vector<double>> frame_lengths;  // arc length along segs[k] of each frame after its start
  std::vector<Eigen::Vector2d> path{kx[0]};
  std::vector<double> frame_data_time{0.0};       // cumulative data time of each frame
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
    if (o.tempo_data) seconds = seg_need[k];
    if (seconds > 0) {
      if (seconds / out_dt > 100000) fail("{:.4g} s at {:.4g} s per frame is too many frames", seconds, out_dt);
      n = std::max(1, static_cast<int>(std::lround(seconds / out_dt)));
    }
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
  for (size_t k = 0; k < segs.size(); ++k) r.over_range = std::max(r.over_range, r.segment_need_seconds[k] / r.segment_seconds[k]);
  // The straight segments at the same fractions of each segment, for comparison.
  std::vector<Eigen::Vector2d> straight{kx[0]};
  for (size_t k = 0; k + 1 < kx.size(); ++k) {
    const double L = std::max(length(segs[k]), 1e-300);
    for (double a : frame_lengths[k]) straight.push_back(kx[k] + (kx[k + 1] - kx[k]) * std::clamp(a / L, 0.0, 1.0));
  }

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
  r.clip.frames = decode_timed(features_at(r.path, &r.clamped_values), frame_dt);

  // 4. Feet: contacts from the training rows nearest in latent space, lock and clamp.
  r.key_change.assign(keys.size(), 0.0);
  r.key_locked.assign(keys.size(), false);
  if (o.foot_lock && !feet.figure.legs.empty()) {
    std::vector<std::vector<bool>> contact = feet.contacts_at(model, path, motion::make_track(r.clip, feet.figure.root), true);
    r.root_anchor_shift = motion::anchor_root_to_contacts(r.clip, feet.figure, contact);
    motion::FootLockOptions fo;
    r.lock = motion::apply_foot_lock(r.clip, feet.figure, feet.floor, contact, fo);
    r.foot_lock = true;
    for (size_t k = 0; k < keys.size(); ++k) {
      r.key_change[k] = r.lock.frame_change[static_cast<size_t>(r.key_frames[k])];
      r.key_locked[k] = r.key_change[k] > 0;
    }
  }
  r.metrics = motion::compare_motion(r.clip, feet.clips);
  return r;
}

nlohmann::json synth_to_json(const SynthResult& r, const SynthOptions& o) {
  nlohmann::json j;
  j["format"] = "posemap-synth";
  j["version"] = 1;
  j["frames"] = r.path.rows();
  j["frame_time"] = r.clip.frame_time;
  j["fps"] = 1.0 / r.clip.frame_time;
  j["seconds"] = static_cast<double>(r.path.rows() - 1) * r.clip.frame_time;
  nlohmann::json path = nlohmann::json::array();
  for (Eigen::Index i = 0; i < r.path.rows(); ++i) path.push_back({r.path(i, 0), r.path(i, 1)});
  j["path"] = path;
  j["height"] = std::vector<double>(r.height.data(), r.height.data() + r.height.size());
  const double cm = r.metrics ? r.metrics->figure.cm_per_unit : 1.0;
  nlohmann::json keys = nlohmann::json::array();
  for (size_t k = 0; k < r.keys.size(); ++k)
    keys.push_back({{"spec", r.keys[k].spec.text},
                    {"x", {r.keys[k].x.x(), r.keys[k].x.y()}},
                    {"frame", r.key_frames[k]},
                    {"description", r.keys[k].description},
                    {"lock_change", k < r.key_change.size() ? r.key_change[k] : 0.0},
                    {"lock_change_cm", (k < r.key_change.size() ? r.key_change[k] : 0.0) * cm}});
  j["keys"] = keys;
  j["mean_height"] = r.mean_height;
  j["straight_mean_height"] = r.straight_mean_height;
  j["latent_length"] = r.latent_length;
  j["tempo"] = r.tempo;
  nlohmann::json timing = o.tempo_data ? nlohmann::json("data")
                          : !o.segment_seconds.empty() ? nlohmann::json("seconds")
                          : o.duration > 0 ? nlohmann::json("duration")
                                           : nlohmann::json("frames");
  j["options"] = {{"path", path_kind_name(o.path)},
                  {"frames_per_segment", o.tempo_data || !o.segment_seconds.empty() || o.duration > 0
                                             ? nlohmann::json(nullptr)
                                             : nlohmann::json(o.frames_per_segment)},
                  {"tempo", o.tempo_data ? "data" : "fixed"},
                  {"timing", timing},
                  {"smooth", o.smooth},
                  {"foot_lock", o.foot_lock}};
  if (!o.segment_seconds.empty()) j["options"]["seconds"] = o.segment_seconds;
  if (o.duration > 0) j["options"]["duration"] = o.duration;
  j["clamped_values"] = r.clamped_values;
  j["retiming"] = {{"speed_limit", r.speed_limit},
                   {"speed_limit_cm", r.speed_limit * cm},
                   {"turn_limit_deg_per_s", r.turn_limit},
                   {"segment_need_seconds", r.segment_need_seconds},
                   {"segment_seconds", r.segment_seconds},
                   {"over_range", r.over_range}};
  j["foot_lock"] = {{"enabled", r.foot_lock},
                    {"locked_frames", r.lock.locked_frames},
                    {"unreachable", r.lock.unreachable},
                    {"root_lift_max", r.lock.root_lift_max},
                    {"root_lift_max_cm", r.lock.root_lift_max * cm},
                    {"root_anchor_shift", r.root_anchor_shift},
                    {"root_anchor_shift_cm", r.root_anchor_shift * cm}};
  if (!std::isnan(r.height_floor)) {
    nlohmann::json spans = nlohmann::json::array();
    for (auto [a, b] : r.below_floor) spans.push_back({a, b});
    j["confident"] = {{"floor", r.height_floor}, {"min_height", r.min_path_height}, {"below_floor", spans}};
  }
  if (r.metrics) j["metrics"] = motion::metrics_to_json(*r.metrics);
  return j;
}

Image render_path_picture(const model::PoseModel& model, const SynthResult& r, int size, const std::string& title) {
  maps::LatentField field = maps::compute_latent_field(model, 100, 0.0);
  // Widen the box so a path leaving the training box stays visible.
  maps::LatentBox box = field.grid.box;
  for (Eigen::Index i = 0; i < r.path.rows(); ++i) {
    box.x0 = std::min(box.x0, r.path(i, 0));
    box.x1 = std::max(box.x1, r.path(i, 0));
    box.y0 = std::min(box.y0, r.path(i, 1));
    box.y1 = std::max(box.y1, r.path(i, 1));
  }
  if (box.x0 != field.grid.box.x0 || box.x1 != field.grid.box.x1 || box.y0 != field.grid.box.y0 ||
      box.y1 != field.grid.box.y1) {
    maps::Grid g{box, 100};
    field = maps::latent_field_from(g, model.height(g.points()));
  }
  maps::LatentPictureOptions o;
  o.size = size;
  o.title = title.empty() ? fmt::format("Synthesised path: {} frames, mean h {:.4g} (straight {:.4g})",
                                        r.path.rows(), r.mean_height, r.straight_mean_height)
                          : title;
  Image img = maps::render_latent_picture(model, field, o);
  const int scale = size >= 480 ? 2 : 1;
  const int th = Image::text_height(scale);
  maps::PlotFrame f{field.grid.box, 16 + Image::text_width("-0.00", scale) + 10, 20 + 2 * th, size, size};
  // Straight segments, dashed, for comparison.
  for (size_t k = 0; k + 1 < r.keys.size(); ++k) {
    Eigen::Vector2d a = r.keys[k].x, b = r.keys[k + 1].x;
    for (int d = 0; d < 40; d += 2) {
      Eigen::MatrixXd seg(2, 2);
      seg.row(0) = (a + (b - a) * (d / 40.0)).transpose();
      seg.row(1) = (a + (b - a) * ((d + 1) / 40.0)).transpose();
      f.draw_path(img, seg, Rgb{90, 90, 90}, 1.2);
    }
  }
  f.draw_path(img, r.path, Rgb{215, 48, 39}, 2.5);
  for (size_t k = 0; k < r.keys.size(); ++k) {
    f.draw_marker(img, r.keys[k].x, Rgb{215, 48, 39}, 7);
    Eigen::Vector2d p = f.to_pixel(r.keys[k].x);
    std::string label = std::to_string(k + 1);
    img.fill_rect(static_cast<int>(p.x()) + 9, static_cast<int>(p.y()) - th - 5,
                  static_cast<int>(p.x()) + 13 + Image::text_width(label, scale), static_cast<int>(p.y()) - 1,
                  Rgb{255, 255, 255});
    img.text(static_cast<int>(p.x()) + 11, static_cast<int>(p.y()) - th - 3, label, Rgb{34, 34, 34}, scale);
  }
  return img;
}

}  // namespace posemap::synth
