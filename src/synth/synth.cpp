#include "synth/synth.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <queue>

#include "base/error.h"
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

// Centripetal-free uniform Catmull-Rom between keys[k] and keys[k+1].
Polyline catmull_rom(const std::vector<Eigen::Vector2d>& keys, size_t k, int n) {
  const Eigen::Vector2d& p1 = keys[k];
  const Eigen::Vector2d& p2 = keys[k + 1];
  Eigen::Vector2d p0 = k > 0 ? keys[k - 1] : 2 * p1 - p2;
  Eigen::Vector2d p3 = k + 2 < keys.size() ? keys[k + 2] : 2 * p2 - p1;
  Polyline out;
  for (int i = 0; i <= n; ++i) {
    double t = static_cast<double>(i) / n, t2 = t * t, t3 = t2 * t;
    out.push_back(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 +
                         (-p0 + 3 * p1 - 3 * p2 + p3) * t3));
  }
  out.front() = p1;
  out.back() = p2;
  return out;
}

// The height field and Dijkstra on it, for confident paths.
struct ConfidenceGrid {
  maps::Grid grid;
  Eigen::VectorXd h;
  std::vector<double> penalty;  // per cell: 1 + λ·(h_max − h)/(h_max − h_min)

  ConfidenceGrid(const gp::PoseModel& model, int size, double lambda) {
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

// Latent steps of the training clips, for --tempo data.
struct TempoField {
  std::vector<Eigen::Vector2d> mid;
  std::vector<double> step;
  double median = 0.0;
  double gamma = 1.0;

  explicit TempoField(const gp::PoseModel& model) {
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

std::vector<ResolvedKey> resolve_keys(const gp::PoseModel& model, const std::vector<KeySpec>& keys,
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
        maps::PoseFromFile pose = maps::read_pose_frame(model, k.file, k.index);
        Eigen::MatrixXd x = model.project(pose.features);
        r.x = x.row(0).head<2>().transpose();
        r.description = fmt::format("{} frame {} (inverse mapping)", k.file, k.index);
        break;
      }
      case KeySpec::Kind::Query: {
        if (!query_maps) {
          maps::Parts parts = context.parts ? *context.parts : maps::model_parts(model);
          maps::BasePose base = maps::resolve_base_pose(model, context.base);
          maps::GridPoseOptions go;
          go.grid = context.grid;
          go.keep_heading = context.keep_heading;
          maps::MapOptions mo;
          mo.levels = context.levels;
          mo.normalization = context.normalization;
          query_maps = maps::compute_pose_maps(model, maps::compute_grid_poses(model, go), parts, base, mo);
        }
        maps::Query q{k.labels, context.levels, context.threshold};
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
  if (text == "confident") return PathKind::Confident;
  fail("unknown path '{}' (expected linear or confident)", text);
}

double latent_speed_near(const gp::PoseModel& model, const Eigen::Vector2d& x) {
  return TempoField(model).at(x);
}

SynthResult synthesize(const gp::PoseModel& model, const std::vector<ResolvedKey>& keys,
                       const SynthOptions& o) {
  model.require_motion("motion synthesis");
  if (keys.size() < 2) fail("synthesis needs at least two keys (a start and an end); got {}", keys.size());
  if (model.latent_dim() != 2)
    fail("synthesis needs a 2-D latent space; this model has {} latent dimension(s)", model.latent_dim());
  if (!o.tempo_data && (o.frames_per_segment < 1 || o.frames_per_segment > 100000))
    fail("--frames-per-segment must be between 1 and 100000 (got {})", o.frames_per_segment);
  if (o.path == PathKind::Confident && (o.grid < 8 || o.grid > 1024))
    fail("the confident path's grid must be between 8 and 1024 (got {})", o.grid);
  std::vector<Eigen::Vector2d> kx;
  for (const auto& k : keys) kx.push_back(k.x);

  // 1. One polyline per segment, from key k to key k+1.
  constexpr int kDense = 256;
  std::vector<Polyline> segs;
  std::optional<ConfidenceGrid> conf;
  if (o.path == PathKind::Confident) conf.emplace(model, o.grid, o.confidence);
  for (size_t k = 0; k + 1 < kx.size(); ++k) {
    Polyline p;
    if (o.path == PathKind::Linear) {
      p = o.smooth ? catmull_rom(kx, k, kDense) : resample({kx[k], kx[k + 1]}, kDense);
    } else {
      p = conf->path(kx[k], kx[k + 1]);
      p = resample(p, std::max(kDense, static_cast<int>(p.size()) * 4));
      // Smoothing removes the grid's staircase; the width is about two cells.
      smooth_inplace(p, o.smooth ? 400 : 120);
      p = resample(p, kDense);
    }
    segs.push_back(std::move(p));
  }

  // 2. Frames per segment, and where they fall.
  std::optional<TempoField> tempo;
  if (o.tempo_data) tempo.emplace(model);
  SynthResult r;
  r.keys = keys;
  // Frames along polylines: per segment n frames (fixed, or from the data's
  // tempo), the last exactly on the next key.
  auto sample = [&](const std::vector<Polyline>& polylines, std::vector<int>* key_frames, double* total_length) {
    std::vector<Eigen::Vector2d> path{kx[0]};
    if (key_frames) key_frames->push_back(0);
    for (size_t k = 0; k < polylines.size(); ++k) {
      const Polyline& p = polylines[k];
      if (total_length) *total_length += length(p);
      // Cumulative arc length and "time" (arc length / local training speed).
      std::vector<double> s(p.size(), 0.0), tau(p.size(), 0.0);
      for (size_t i = 1; i < p.size(); ++i) {
        double ds = (p[i] - p[i - 1]).norm();
        s[i] = s[i - 1] + ds;
        tau[i] = tau[i - 1] + (tempo ? ds / tempo->at(0.5 * (p[i] + p[i - 1])) : ds);
      }
      int n = o.frames_per_segment;
      if (tempo) {
        if (tau.back() > 100000) fail("the path needs {:.0f} frames at the data's tempo; that is too many", tau.back());
        n = std::max(1, static_cast<int>(std::lround(tau.back())));
      }
      std::vector<double> at;
      for (int f = 1; f <= n; ++f) {
        double t = tau.back() * f / n;
        auto it = std::lower_bound(tau.begin(), tau.end(), t);
        size_t i = std::clamp<size_t>(static_cast<size_t>(it - tau.begin()), 1, tau.size() - 1);
        double span = tau[i] - tau[i - 1];
        double fr = span > 0 ? (t - tau[i - 1]) / span : 1.0;
        at.push_back(s[i - 1] + fr * (s[i] - s[i - 1]));
      }
      Polyline pts = at_lengths(p, at);
      pts.back() = kx[k + 1];  // the key itself, exactly
      path.insert(path.end(), pts.begin(), pts.end());
      if (key_frames) key_frames->push_back(static_cast<int>(path.size()) - 1);
    }
    return path;
  };
  std::vector<Eigen::Vector2d> path = sample(segs, &r.key_frames, &r.latent_length);
  std::vector<Polyline> lines;
  for (size_t k = 0; k + 1 < kx.size(); ++k) lines.push_back(resample({kx[k], kx[k + 1]}, kDense));
  std::vector<Eigen::Vector2d> straight = sample(lines, nullptr, nullptr);

  // 3. Heights, poses, the clip.
  auto to_matrix = [](const std::vector<Eigen::Vector2d>& v) {
    Eigen::MatrixXd M(static_cast<Eigen::Index>(v.size()), 2);
    for (size_t i = 0; i < v.size(); ++i) M.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
    return M;
  };
  r.path = to_matrix(path);
  r.height = model.height(r.path);
  r.mean_height = r.height.mean();
  r.straight_mean_height = model.height(to_matrix(straight)).mean();
  r.tempo = path.size() > 1 ? r.latent_length / static_cast<double>(path.size() - 1) : 0.0;
  Eigen::MatrixXd features;
  model.predict(r.path, &features, nullptr);
  r.clip.name = "synth";
  r.clip.skeleton = model.skeleton();
  r.clip.frame_time = model.frame_time();
  r.clip.frames = model.encoding().decode(features, o.start);
  return r;
}

nlohmann::json synth_to_json(const SynthResult& r, const SynthOptions& o) {
  nlohmann::json j;
  j["format"] = "posemap-synth";
  j["version"] = 1;
  j["frames"] = r.path.rows();
  j["frame_time"] = r.clip.frame_time;
  nlohmann::json path = nlohmann::json::array();
  for (Eigen::Index i = 0; i < r.path.rows(); ++i) path.push_back({r.path(i, 0), r.path(i, 1)});
  j["path"] = path;
  j["height"] = std::vector<double>(r.height.data(), r.height.data() + r.height.size());
  nlohmann::json keys = nlohmann::json::array();
  for (size_t k = 0; k < r.keys.size(); ++k)
    keys.push_back({{"spec", r.keys[k].spec.text},
                    {"x", {r.keys[k].x.x(), r.keys[k].x.y()}},
                    {"frame", r.key_frames[k]},
                    {"description", r.keys[k].description}});
  j["keys"] = keys;
  j["mean_height"] = r.mean_height;
  j["straight_mean_height"] = r.straight_mean_height;
  j["latent_length"] = r.latent_length;
  j["tempo"] = r.tempo;
  j["options"] = {{"path", o.path == PathKind::Linear ? "linear" : "confident"},
                  {"frames_per_segment", o.tempo_data ? nlohmann::json(nullptr) : nlohmann::json(o.frames_per_segment)},
                  {"tempo", o.tempo_data ? "data" : "fixed"},
                  {"smooth", o.smooth}};
  return j;
}

Image render_path_picture(const gp::PoseModel& model, const SynthResult& r, int size, const std::string& title) {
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
