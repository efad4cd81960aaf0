// The geometry the synthesis draws latent paths with (synth.cpp): polylines,
// a C² spline, the two graphs of the confident path (grid cells and training
// points) with one Dijkstra, and the training clips' latent tempo.  Internal
// to src/synth.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <utility>
#include <vector>

#include "base/error.h"
#include "maps/latent_picture.h"
#include "maps/pose_maps.h"
#include "model/pose_model.h"

namespace posemap::synth::detail {

using Polyline = std::vector<Eigen::Vector2d>;

inline double length(const Polyline& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

// Points along a polyline at arc lengths `s` (ascending, within [0, length]).
inline Polyline at_lengths(const Polyline& p, const std::vector<double>& s) {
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
inline Polyline resample(const Polyline& p, int n) {
  double L = length(p);
  std::vector<double> s(static_cast<size_t>(n + 1));
  for (int i = 0; i <= n; ++i) s[static_cast<size_t>(i)] = L * i / n;
  Polyline out = at_lengths(p, s);
  out.front() = p.front();
  out.back() = p.back();
  return out;
}

// Laplacian smoothing with both ends pinned (keys stay exact).
inline void smooth_inplace(Polyline& p, int iterations) {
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

// Dijkstra from s until t is settled on a graph given by `for_each_edge(c,
// relax)`, which calls relax(m, w) for every edge c -> m of weight w >= 0.
// Returns each node's predecessor on its shortest path (-1: none or s).
template <typename ForEachEdge>
std::vector<int> shortest_paths(int n, int s, int t, const ForEachEdge& for_each_edge) {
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
    for_each_edge(c, [&, d = d, c = c](int m, double w) {
      if (d + w < dist[static_cast<size_t>(m)]) {
        dist[static_cast<size_t>(m)] = d + w;
        prev[static_cast<size_t>(m)] = c;
        queue.push({d + w, m});
      }
    });
  }
  return prev;
}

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
    const double dx = (grid.box.x1 - grid.box.x0) / (G - 1), dy = (grid.box.y1 - grid.box.y0) / (G - 1);
    // The 8 neighbours of a cell, each step costing its length × the mean penalty.
    const std::vector<int> prev = shortest_paths(n, s, t, [&](int c, const auto& relax) {
      int cx = c % G, cy = c / G;
      for (int oy = -1; oy <= 1; ++oy)
        for (int ox = -1; ox <= 1; ++ox) {
          if (!ox && !oy) continue;
          int nx = cx + ox, ny = cy + oy;
          if (nx < 0 || ny < 0 || nx >= G || ny >= G) continue;
          int m = ny * G + nx;
          double len = std::hypot(ox * dx, oy * dy);
          relax(m, len * 0.5 * (penalty[static_cast<size_t>(c)] + penalty[static_cast<size_t>(m)]));
        }
    });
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
    const std::vector<int> prev = shortest_paths(n, s, t, [&](int c, const auto& relax) {
      for (auto [m, w] : edges[static_cast<size_t>(c)]) relax(m, w);
    });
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

// Dense points of a segment's polyline and their heights, for the floor check.
inline double min_height_on(const model::PoseModel& model, const Polyline& p, std::vector<double>* h) {
  Eigen::MatrixXd X(static_cast<Eigen::Index>(p.size()), 2);
  for (size_t i = 0; i < p.size(); ++i) X.row(static_cast<Eigen::Index>(i)) = p[i].transpose();
  Eigen::VectorXd v = model.height(X);
  if (h) h->assign(v.data(), v.data() + v.size());
  return v.minCoeff();
}

}  // namespace posemap::synth::detail
