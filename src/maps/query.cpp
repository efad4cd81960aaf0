#include "maps/query.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <utility>

#include "base/error.h"

namespace posemap::maps {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '{' || s.front() == '[')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '}' || s.back() == ']')) s.remove_suffix(1);
  return s;
}

bool parse_double(std::string_view s, double& v) {
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && ptr == s.data() + s.size() && !s.empty() && std::isfinite(v);
}

}  // namespace

std::optional<int> parse_label(std::string_view text) {
  const std::string_view item = trim(text);
  if (item == "*" || item == "L0" || item == "l0" || item == "any") return 0;
  std::string_view digits = item;
  if (!digits.empty() && (digits.front() == 'L' || digits.front() == 'l')) digits.remove_prefix(1);
  int v = -1;
  auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (ec != std::errc() || ptr != digits.data() + digits.size() || digits.empty() || v < 0) return std::nullopt;
  return v;
}

std::string format_label(int label) { return fmt::format("L{}", label); }

Labels parse_labels(std::string_view text) {
  Labels labels{};
  std::string_view s = trim(text);
  size_t count = 0;
  while (true) {
    size_t comma = s.find(',');
    std::string_view item = trim(s.substr(0, comma));
    if (count >= kPartCount)
      fail("labels '{}': expected exactly {} labels (right leg, left leg, right arm, left arm, body)",
           text, kPartCount);
    const std::optional<int> v = parse_label(item);
    if (!v)
      fail("labels '{}': item {} '{}' is not a label (L0 = any, L1 = very different .. L5 = very similar)", text,
           count + 1, item);
    labels[count++] = *v;
    if (comma == std::string_view::npos) break;
    s = s.substr(comma + 1);
  }
  if (count != kPartCount)
    fail("labels '{}': expected exactly {} labels (right leg, left leg, right arm, left arm, body), got {}",
         text, kPartCount, count);
  return labels;
}

std::string format_labels(const Labels& labels) {
  std::string s;
  for (int k = 0; k < kPartCount; ++k) s += (k ? "," : "") + format_label(labels[static_cast<size_t>(k)]);
  return s;
}

Threshold parse_threshold(std::string_view text) {
  Threshold t;
  std::string_view s = trim(text);
  if (s.empty() || s == "none") return t;
  if (s.front() == 'p' || s.front() == 'P') {
    double p;
    if (!parse_double(s.substr(1), p) || p < 0 || p > 100)
      fail("threshold '{}': pP needs a percentile P between 0 and 100 (e.g. p25)", text);
    t.kind = Threshold::Kind::Percentile;
    t.value = p;
    return t;
  }
  double h;
  if (!parse_double(s, h))
    fail("threshold '{}': expected a height (e.g. -12.5) or a percentile of the training points' "
         "heights (e.g. p25)",
         text);
  t.kind = Threshold::Kind::Absolute;
  t.value = h;
  return t;
}

double resolve_threshold(const model::PoseModel& model, const Threshold& t) {
  switch (t.kind) {
    case Threshold::Kind::None: return -std::numeric_limits<double>::infinity();
    case Threshold::Kind::Absolute: return t.value;
    case Threshold::Kind::Percentile: {
      Eigen::VectorXd h = model.height(model.latent());
      std::vector<double> v(h.data(), h.data() + h.size());
      std::sort(v.begin(), v.end());
      double pos = t.value / 100.0 * static_cast<double>(v.size() - 1);
      auto i = static_cast<size_t>(std::floor(pos));
      size_t j = std::min(i + 1, v.size() - 1);
      return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
    }
  }
  return 0.0;
}

LevelSteps level_steps(const std::array<int, kPartCount>& level, const Labels& asked) {
  LevelSteps s;
  for (int j = 0; j < kPartCount; ++j) {
    const auto ju = static_cast<size_t>(j);
    if (asked[ju] == 0) continue;
    const int d = std::abs(level[ju] - asked[ju]);
    s.total += d;
    s.worst = std::max(s.worst, d);
  }
  return s;
}

int near_class(const LevelSteps& steps) { return steps.worst <= kNearStepLimit ? 0 : 1; }

bool nearer_match(const Candidate& p, const Candidate& q, const Labels& asked) {
  const LevelSteps sp = level_steps(p.level, asked), sq = level_steps(q.level, asked);
  const int cp = near_class(sp), cq = near_class(sq);
  if (cp != cq) return cp < cq;
  if (sp.total != sq.total) return sp.total < sq.total;
  if (p.height != q.height) return p.height > q.height;
  if (p.score != q.score) return p.score > q.score;
  return p.cell < q.cell;
}

namespace {

// One query over one set of maps: the cell tests, the connected regions and
// the diagnosis of an empty answer, over the maps' levels and heights.
class QueryRun {
 public:
  QueryRun(const PoseMaps& maps, const Labels& labels, double threshold)
      : maps_(maps), L_(labels), threshold_(threshold), cells_(maps.grid.cells()), G_(maps.grid.size) {}

  int level(int j, int c) const { return maps_.level[static_cast<size_t>(j)][static_cast<size_t>(c)]; }
  // Cell c has every label (part skip_part wants override_level instead)
  // and, with use_threshold, h(x) ≥ the threshold.
  bool passes(int c, int skip_part, int override_level, bool use_threshold) const {
    if (use_threshold && !(maps_.height(c) >= threshold_)) return false;
    for (int j = 0; j < kPartCount; ++j) {
      int want = j == skip_part ? override_level : L_[static_cast<size_t>(j)];
      if (want != 0 && level(j, c) != want) return false;
    }
    return true;
  }
  // I(φ) = Σ_j δ_j b_j(x).
  double score(int c) const {
    double s = 0;
    for (int j = 0; j < kPartCount; ++j)
      if (L_[static_cast<size_t>(j)] != 0) s += maps_.b[static_cast<size_t>(j)][static_cast<size_t>(c)];
    return s;
  }
  // Connected regions (8-neighbour) of a mask; each region's best cell is a
  // candidate, ranked by height, then score.
  std::vector<Candidate> regions_of(const std::vector<std::uint8_t>& mask) const;
  // The captured poses (reconstructed training frames) with the asked levels.
  std::vector<QueryAnswer::CapturedPose> captured(const model::PoseModel& model) const;
  // Why an empty answer is empty (a.diagnosis, binding, max_threshold,
  // message) and its nearest matches.
  void diagnose(QueryAnswer& a, int levels) const;

 private:
  void nearest(QueryAnswer& a) const;

  const PoseMaps& maps_;
  const Labels& L_;
  double threshold_;
  int cells_, G_;
};

std::vector<Candidate> QueryRun::regions_of(const std::vector<std::uint8_t>& mask) const {
  std::vector<Candidate> out;
  std::vector<int> region(static_cast<size_t>(cells_), -1);
  std::vector<int> stack;
  int regions = 0;
  for (int c0 = 0; c0 < cells_; ++c0) {
    if (!mask[static_cast<size_t>(c0)] || region[static_cast<size_t>(c0)] >= 0) continue;
    Candidate best;
    best.cell = -1;
    stack.assign(1, c0);
    region[static_cast<size_t>(c0)] = regions;
    int size = 0;
    while (!stack.empty()) {
      int c = stack.back();
      stack.pop_back();
      ++size;
      double h = maps_.height(c), sc = score(c);
      if (best.cell < 0 || h > best.height || (h == best.height && sc > best.score)) {
        best.cell = c;
        best.height = h;
        best.score = sc;
      }
      int cx = c % G_, cy = c / G_;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          int nx = cx + dx, ny = cy + dy;
          if (nx < 0 || ny < 0 || nx >= G_ || ny >= G_) continue;
          int n = ny * G_ + nx;
          if (mask[static_cast<size_t>(n)] && region[static_cast<size_t>(n)] < 0) {
            region[static_cast<size_t>(n)] = regions;
            stack.push_back(n);
          }
        }
    }
    best.region_cells = size;
    best.x = maps_.grid.point(best.cell);
    for (int j = 0; j < kPartCount; ++j) {
      best.level[static_cast<size_t>(j)] = level(j, best.cell);
      best.b[static_cast<size_t>(j)] = maps_.b[static_cast<size_t>(j)][static_cast<size_t>(best.cell)];
    }
    out.push_back(best);
    ++regions;
  }
  std::sort(out.begin(), out.end(), [](const Candidate& p, const Candidate& q) {
    if (p.height != q.height) return p.height > q.height;
    if (p.score != q.score) return p.score > q.score;
    return p.cell < q.cell;
  });
  for (size_t k = 0; k < out.size(); ++k) out[k].rank = static_cast<int>(k) + 1;
  return out;
}

std::vector<QueryAnswer::CapturedPose> QueryRun::captured(const model::PoseModel& model) const {
  std::vector<QueryAnswer::CapturedPose> out;
  for (size_t r = 0; r < maps_.captured_level.size(); ++r) {
    bool all = true;
    for (int j = 0; j < kPartCount; ++j)
      if (L_[static_cast<size_t>(j)] != 0 && maps_.captured_level[r][static_cast<size_t>(j)] != L_[static_cast<size_t>(j)])
        all = false;
    if (all) out.push_back({static_cast<int>(r), {}, 0, {0, 0}, 0.0, maps_.captured_level[r]});
  }
  if (out.empty() || model.latent_dim() != 2) return out;
  const Eigen::VectorXd ht = model.height(model.latent());
  for (auto& p : out) {
    p.x = model.latent().row(p.row).transpose();
    p.height = ht(p.row);
    for (const auto& s : model.segments())
      if (p.row >= s.first_row && p.row < s.first_row + s.rows) {
        p.clip = s.name;
        p.index = p.row - s.first_row;
      }
  }
  std::stable_sort(out.begin(), out.end(), [](const auto& p, const auto& q) { return p.height > q.height; });
  return out;
}

void QueryRun::nearest(QueryAnswer& a) const {
  // Each confident cell's (class, total) key (nearer_match's first two
  // criteria); the nearest matches are the regions of the cells with the best.
  using Key = std::pair<int, int>;
  const Key none{std::numeric_limits<int>::max(), std::numeric_limits<int>::max()};
  Key best = none;
  std::vector<Key> key(static_cast<size_t>(cells_), none);
  for (int c = 0; c < cells_; ++c) {
    if (!(maps_.height(c) >= threshold_)) continue;
    std::array<int, kPartCount> lv{};
    for (int j = 0; j < kPartCount; ++j) lv[static_cast<size_t>(j)] = level(j, c);
    const LevelSteps st = level_steps(lv, L_);
    key[static_cast<size_t>(c)] = {near_class(st), st.total};
    best = std::min(best, key[static_cast<size_t>(c)]);
  }
  if (best == none) return;
  std::vector<std::uint8_t> near(static_cast<size_t>(cells_), 0);
  for (int c = 0; c < cells_; ++c) near[static_cast<size_t>(c)] = key[static_cast<size_t>(c)] == best;
  a.nearest_distance = best.second;
  a.nearest = regions_of(near);
  for (Candidate& c : a.nearest) c.worst_steps = level_steps(c.level, L_).worst;
  // Every region shares the key, so this keeps regions_of's order; it makes
  // the list follow nearer_match whatever regions_of ranks by.
  std::stable_sort(a.nearest.begin(), a.nearest.end(),
                   [this](const Candidate& p, const Candidate& q) { return nearer_match(p, q, L_); });
  for (size_t k = 0; k < a.nearest.size(); ++k) a.nearest[k].rank = static_cast<int>(k) + 1;
}

void QueryRun::diagnose(QueryAnswer& a, int levels) const {
  int labels_only = 0;
  double hmax = -std::numeric_limits<double>::infinity();
  for (int c = 0; c < cells_; ++c)
    if (passes(c, -1, 0, false)) {
      ++labels_only;
      hmax = std::max(hmax, maps_.height(c));
    }
  if (labels_only > 0) a.max_threshold = hmax;
  int best_part = -1, best_without = 0;
  for (int j = 0; j < kPartCount; ++j) {
    int want = L_[static_cast<size_t>(j)];
    if (want == 0) continue;
    PartDiagnosis d;
    d.part = j;
    d.label = want;
    for (int c = 0; c < cells_; ++c) {
      if (level(j, c) == want) ++d.cells_alone;
      if (passes(c, j, 0, true)) ++d.cells_without;
    }
    auto nonempty_with = [&](int l) {
      for (int c = 0; c < cells_; ++c)
        if (passes(c, j, l, true)) return true;
      return false;
    };
    for (int l = want - 1; l >= 1 && d.cells_without > 0; --l)
      if (nonempty_with(l)) {
        d.nearest_below = l;
        break;
      }
    for (int l = want + 1; l <= levels && d.cells_without > 0; ++l)
      if (nonempty_with(l)) {
        d.nearest_above = l;
        break;
      }
    if (d.cells_without > best_without) {
      best_without = d.cells_without;
      best_part = j;
    }
    a.diagnosis.push_back(d);
  }
  nearest(a);
  if (labels_only > 0) {
    a.binding = "threshold";
    a.message = fmt::format(
        "no cell passes: {} cells match the labels but none has h(x) >= {:.4g}; the highest is {:.4g}",
        labels_only, a.threshold_height, hmax);
  } else if (best_part >= 0) {
    const PartDiagnosis* d = nullptr;
    for (const auto& x : a.diagnosis)
      if (x.part == best_part) d = &x;
    a.binding = fmt::format("{} = {}", part_title(best_part), format_label(L_[static_cast<size_t>(best_part)]));
    std::string alt;
    if (d->nearest_below) alt += format_label(*d->nearest_below);
    if (d->nearest_above) alt += (alt.empty() ? "" : " or ") + format_label(*d->nearest_above);
    a.message = fmt::format(
        "no cell passes: the binding constraint is {} ({} cells have that level, but none of the {} "
        "cells that pass every other constraint){}",
        a.binding, d->cells_alone, d->cells_without,
        alt.empty() ? std::string() : fmt::format("; {} for {} would give an answer", alt, part_title(best_part)));
  } else {
    a.binding = "several labels";
    std::string parts;
    for (const auto& d : a.diagnosis)
      parts += fmt::format("{}{} = {} ({} cells)", parts.empty() ? "" : ", ", part_title(d.part),
                           format_label(d.label), d.cells_alone);
    a.message = fmt::format("no cell passes, and relaxing any single label does not help: {}",
                            parts.empty() ? std::string("no labels") : parts);
  }
}

}  // namespace

QueryAnswer run_query(const model::PoseModel& model, const PoseMaps& maps, const Query& query) {
  if (query.levels != maps.levels)
    fail("the query has {} levels but the maps were computed with {}", query.levels, maps.levels);
  for (int j = 0; j < kPartCount; ++j) {
    int l = query.labels[static_cast<size_t>(j)];
    if (l < 0 || l > query.levels)
      fail("label L{} for {} is out of range: with {} levels use L0 (any) .. L{}", l, part_title(j),
           query.levels, query.levels);
  }
  const int cells = maps.grid.cells();
  if (maps.height.size() != cells) fail("the maps carry no heights h(x); compute them with heights");
  QueryAnswer a;
  a.query = query;
  a.threshold_height = resolve_threshold(model, query.threshold);
  const QueryRun run(maps, query.labels, a.threshold_height);
  a.mask.assign(static_cast<size_t>(cells), 0);
  for (int c = 0; c < cells; ++c)
    if (run.passes(c, -1, 0, true)) {
      a.mask[static_cast<size_t>(c)] = 1;
      ++a.cells;
    }
  for (int c = 0; c < cells; ++c) a.confident_cells += maps.height(c) >= a.threshold_height;
  a.captured = run.captured(model);
  a.captured_matches = static_cast<int>(a.captured.size());
  a.candidates = run.regions_of(a.mask);
  if (!a.empty()) {
    a.message = fmt::format("{} cells in {} region(s); best candidate at ({:.4g}, {:.4g}) with h = {:.4g}",
                            a.cells, a.candidates.size(), a.candidates[0].x.x(), a.candidates[0].x.y(),
                            a.candidates[0].height);
    return a;
  }
  run.diagnose(a, query.levels);
  if (a.captured_matches == 0 && !maps.captured_level.empty())
    a.message += fmt::format("; none of the {} captured poses has these levels either", maps.captured_level.size());
  else if (a.captured_matches > 0)
    a.message += fmt::format("; {} captured pose(s) have these levels (see 'captured')", a.captured_matches);
  return a;
}

namespace {
nlohmann::json candidate_json(const Candidate& c) {
  nlohmann::json e;
  e["rank"] = c.rank;
  e["x"] = {c.x.x(), c.x.y()};
  e["cell"] = c.cell;
  e["height"] = c.height;
  e["score"] = c.score;
  e["region_cells"] = c.region_cells;
  nlohmann::json lv = nlohmann::json::object(), bv = nlohmann::json::object();
  for (int p = 0; p < kPartCount; ++p) {
    lv[std::string(part_key(p))] = c.level[static_cast<size_t>(p)];
    bv[std::string(part_key(p))] = c.b[static_cast<size_t>(p)];
  }
  e["level"] = lv;
  e["b"] = bv;
  return e;
}
}  // namespace

nlohmann::json query_to_json(const QueryAnswer& a, int max_candidates) {
  nlohmann::json j;
  j["labels"] = format_labels(a.query.labels);
  j["label_order"] = {"right_leg", "left_leg", "right_arm", "left_arm", "body"};
  j["levels"] = a.query.levels;
  if (std::isfinite(a.threshold_height)) j["threshold"] = a.threshold_height;
  else j["threshold"] = nullptr;
  if (a.query.threshold.kind == Threshold::Kind::Percentile) j["threshold_percentile"] = a.query.threshold.value;
  j["cells"] = a.cells;
  j["captured_matches"] = a.captured_matches;
  j["confident_cells"] = a.confident_cells;
  nlohmann::json cap = nlohmann::json::array();
  for (const auto& p : a.captured) {
    if (static_cast<int>(cap.size()) >= max_candidates) break;
    cap.push_back({{"row", p.row}, {"clip", p.clip}, {"index", p.index}, {"x", {p.x.x(), p.x.y()}}, {"height", p.height}, {"level", p.level}});
  }
  j["captured"] = cap;
  j["regions"] = a.candidates.size();
  j["empty"] = a.empty();
  j["message"] = a.message;
  nlohmann::json cands = nlohmann::json::array();
  for (const Candidate& c : a.candidates) {
    if (static_cast<int>(cands.size()) >= max_candidates) break;
    nlohmann::json e = candidate_json(c);
    cands.push_back(e);
  }
  j["candidates"] = cands;
  if (a.empty()) {
    j["binding"] = a.binding;
    if (a.max_threshold) j["max_threshold"] = *a.max_threshold;
    nlohmann::json diag = nlohmann::json::array();
    for (const auto& d : a.diagnosis) {
      nlohmann::json e = {{"part", std::string(part_key(d.part))},
                          {"label", d.label},
                          {"cells_alone", d.cells_alone},
                          {"cells_without", d.cells_without}};
      e["nearest_below"] = d.nearest_below ? nlohmann::json(*d.nearest_below) : nlohmann::json(nullptr);
      e["nearest_above"] = d.nearest_above ? nlohmann::json(*d.nearest_above) : nlohmann::json(nullptr);
      diag.push_back(e);
    }
    j["diagnosis"] = diag;
    j["nearest_distance"] = a.nearest_distance;
    nlohmann::json near = nlohmann::json::array();
    for (const Candidate& c : a.nearest) {
      if (static_cast<int>(near.size()) >= max_candidates) break;
      nlohmann::json e = candidate_json(c);
      e["worst_steps"] = c.worst_steps;  // largest per-part level distance (nearer_match)
      near.push_back(e);
    }
    j["nearest"] = near;
  }
  return j;
}

}  // namespace posemap::maps
