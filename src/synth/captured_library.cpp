// The captured frames' graph (method.md §6.8): jump candidates, the guide's
// distance and Dijkstra's routes.
#include "synth/captured_library.h"

namespace posemap::synth::detail {

std::vector<std::vector<Jump>> jump_lists(const Library& lib) {
  std::vector<std::vector<Jump>> out(static_cast<size_t>(lib.n));
  const int window = std::max(2, static_cast<int>(std::lround(0.2 / lib.dt)));
  for (int u = 0; u < lib.n; ++u) {
    const int due = lib.has_next(u) ? u + 1 : u;
    const int s = lib.seg[static_cast<size_t>(due)];
    // The nearest frames away from this stretch of the clip (its own
    // neighbours in latent space are mostly the frames beside it), and the
    // nearest of the other clips.
    auto near = lib.index->nearest(lib.x(due), kNeighbours, [&](int j) {
      return !(lib.seg[static_cast<size_t>(j)] == s && std::abs(j - due) <= window);
    });
    auto other = lib.index->nearest(lib.x(due), kNeighbours, [&](int j) { return lib.seg[static_cast<size_t>(j)] != s; });
    near.insert(near.end(), other.begin(), other.end());
    std::sort(near.begin(), near.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    near.erase(std::unique(near.begin(), near.end(), [](const auto& a, const auto& b) { return a.second == b.second; }), near.end());
    for (const auto& [d, j] : near) {
      const double m = lib.mismatch(due, j);
      // A jump forward in the same clip skips captured time: it pays for it.
      const double skip = lib.seg[static_cast<size_t>(j)] == s && j > due ? kSkipWeight * (j - due) * lib.dt : 0.0;
      if (std::isfinite(m)) out[static_cast<size_t>(u)].push_back({j, kJumpPrice + m + skip});
    }
  }
  return out;
}

std::vector<double> guide_distance(const Library& lib, const Polyline& guide) {
  Polyline g = guide.size() > 1 ? resample(guide, 128) : guide;
  std::vector<double> d(static_cast<size_t>(lib.n), kInf);
  for (int i = 0; i < lib.n; ++i) {
    const Eigen::Vector2d p = lib.x(i);
    double best = (p - g.front()).norm();
    for (size_t k = 1; k < g.size(); ++k) {
      const Eigen::Vector2d a = g[k - 1], ab = g[k] - g[k - 1];
      const double l2 = ab.squaredNorm();
      const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
      best = std::min(best, (p - a - t * ab).norm());
    }
    d[static_cast<size_t>(i)] = best;
  }
  return d;
}
std::vector<int> route(const Library& lib, const std::vector<std::vector<Jump>>& jumps, const std::vector<double>& node_cost,
                       int a, int b, int lead, std::vector<double>* reached) {
  std::vector<double> dist(static_cast<size_t>(lib.n), kInf);
  std::vector<int> prev(static_cast<size_t>(lib.n), -1);
  using Q = std::pair<double, int>;
  std::priority_queue<Q, std::vector<Q>, std::greater<>> pq;
  dist[static_cast<size_t>(a)] = 0;
  pq.push({0.0, a});
  const int bs = lib.seg[static_cast<size_t>(b)];
  auto relax = [&](int u, int v, double w) {
    const double d = dist[static_cast<size_t>(u)] + w;
    if (d < dist[static_cast<size_t>(v)]) {
      dist[static_cast<size_t>(v)] = d;
      prev[static_cast<size_t>(v)] = u;
      pq.push({d, v});
    }
  };
  while (!pq.empty()) {
    auto [d, u] = pq.top();
    pq.pop();
    if (d > dist[static_cast<size_t>(u)]) continue;
    if (u == b) break;
    if (lib.has_next(u)) relax(u, u + 1, node_cost[static_cast<size_t>(u + 1)]);
    for (const Jump& j : jumps[static_cast<size_t>(u)]) {
      // A jump just before the key leaves no time to blend: dearer the closer.
      double late = 0;
      if (lib.seg[static_cast<size_t>(j.to)] == bs && j.to <= b && b - j.to < lead)
        late = kJumpPrice * (1.0 - static_cast<double>(b - j.to) / lead);
      relax(u, j.to, j.price + late + node_cost[static_cast<size_t>(j.to)]);
    }
  }
  if (reached) *reached = dist;
  if (!std::isfinite(dist[static_cast<size_t>(b)])) return {};
  std::vector<int> out;
  for (int v = b; v >= 0; v = prev[static_cast<size_t>(v)]) {
    out.push_back(v);
    if (v == a) break;
  }
  std::reverse(out.begin(), out.end());
  return out;
}

std::vector<bool> reaching(const Library& lib, const std::vector<std::vector<Jump>>& jumps, int b) {
  std::vector<std::vector<int>> back(static_cast<size_t>(lib.n));
  for (int u = 0; u < lib.n; ++u) {
    if (lib.has_next(u)) back[static_cast<size_t>(u + 1)].push_back(u);
    for (const Jump& j : jumps[static_cast<size_t>(u)]) back[static_cast<size_t>(j.to)].push_back(u);
  }
  std::vector<bool> in(static_cast<size_t>(lib.n), false);
  std::vector<int> stack{b};
  in[static_cast<size_t>(b)] = true;
  while (!stack.empty()) {
    int v = stack.back();
    stack.pop_back();
    for (int u : back[static_cast<size_t>(v)])
      if (!in[static_cast<size_t>(u)]) {
        in[static_cast<size_t>(u)] = true;
        stack.push_back(u);
      }
  }
  return in;
}

}  // namespace posemap::synth::detail
