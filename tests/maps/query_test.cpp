// Target-pose queries on maps of a model trained on real clips.
#include "maps/query.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "base/error.h"
#include "maps/maps_fixture.h"

namespace posemap::maps {
namespace {

const PoseMaps& maps_of_model() {
  static PoseMaps m = [] {
    const model::PoseModel& model = testing::cmu_model();
    GridPoseOptions go;
    go.grid = 40;
    // The query's mechanics on the paper-exact scale (eq. 10 over the grid);
    // balanced_test.cpp checks answers on the default scale.
    return compute_pose_maps(model, compute_grid_poses(model, go), assign_parts(model.skeleton()),
                             resolve_base_pose(model, "frame:131_01:10"), MapOptions{5, Normalization::Grid});
  }();
  return m;
}

bool satisfies(const PoseMaps& m, const Query& q, double threshold, int cell) {
  if (!(m.height(cell) >= threshold)) return false;
  for (int j = 0; j < kPartCount; ++j)
    if (q.labels[j] != 0 && m.level[j][static_cast<size_t>(cell)] != q.labels[j]) return false;
  return true;
}

TEST(Query, CandidatesSatisfyEveryLabelAndCellsOutsideFailOne) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  const PoseMaps& m = maps_of_model();
  // Labels read off the map at a few training points, so answers exist;
  // plus L0 mixes and a percentile threshold.
  int tested_nonempty = 0;
  for (int row : {0, 20, 50, 80}) {
    int cell = m.grid.nearest_cell(model.latent().row(row).head<2>().transpose());
    for (int variant = 0; variant < 2; ++variant) {
      Query q;
      for (int j = 0; j < kPartCount; ++j) q.labels[j] = m.level[j][static_cast<size_t>(cell)];
      if (variant == 1) q.labels[kBody] = 0;
      q.threshold = parse_threshold("p10");
      QueryAnswer a = run_query(model, m, q);
      double thr = resolve_threshold(model, q.threshold);
      EXPECT_DOUBLE_EQ(a.threshold_height, thr);
      int inside = 0;
      for (int c = 0; c < m.grid.cells(); ++c) {
        bool ok = satisfies(m, q, thr, c);
        EXPECT_EQ(a.mask[static_cast<size_t>(c)] != 0, ok) << "cell " << c;
        inside += ok;
      }
      EXPECT_EQ(a.cells, inside);
      for (const Candidate& c : a.candidates) {
        EXPECT_TRUE(satisfies(m, q, thr, c.cell));
        EXPECT_GE(c.height, thr);
        for (int j = 0; j < kPartCount; ++j)
          if (q.labels[j]) {
            EXPECT_EQ(c.level[j], q.labels[j]);
          }
        EXPECT_NEAR((c.x - m.grid.point(c.cell)).norm(), 0.0, 1e-12);
      }
      for (size_t k = 1; k < a.candidates.size(); ++k) {
        EXPECT_GE(a.candidates[k - 1].height, a.candidates[k].height);
        EXPECT_EQ(a.candidates[k].rank, static_cast<int>(k) + 1);
      }
      int region_total = 0;
      for (const Candidate& c : a.candidates) region_total += c.region_cells;
      EXPECT_EQ(region_total, a.cells);
      if (!a.empty()) ++tested_nonempty;
    }
  }
  EXPECT_GE(tested_nonempty, 4);
}

TEST(Query, EmptyAnswersSayWhichConstraintEmptiesThem) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  const PoseMaps& m = maps_of_model();
  // A threshold above every height: the threshold binds.
  Query q;
  q.labels = parse_labels("L0,L0,L0,L0,L5");
  q.threshold = parse_threshold(std::to_string(m.height.maxCoeff() + 1.0));
  QueryAnswer a = run_query(model, m, q);
  EXPECT_TRUE(a.empty());
  EXPECT_EQ(a.binding, "threshold");
  ASSERT_TRUE(a.max_threshold.has_value());
  EXPECT_NEAR(*a.max_threshold, m.height.maxCoeff(), 1e-9 * std::abs(m.height.maxCoeff()) + 1e-9);
  // Search for a label combination that is empty although each label alone is not;
  // the diagnosis's suggested levels must then give answers.
  int checked = 0;
  for (int l0 = 1; l0 <= 5 && checked < 3; ++l0)
    for (int l4 = 1; l4 <= 5 && checked < 3; ++l4) {
      Query e;
      e.labels = {l0, 0, 0, 0, l4};
      QueryAnswer r = run_query(model, m, e);
      if (!r.empty()) continue;
      ++checked;
      EXPECT_FALSE(r.message.empty());
      EXPECT_FALSE(r.binding.empty());
      for (const PartDiagnosis& d : r.diagnosis) {
        for (auto alt : {d.nearest_below, d.nearest_above}) {
          if (!alt) continue;
          Query fixed = e;
          fixed.labels[d.part] = *alt;
          EXPECT_FALSE(run_query(model, m, fixed).empty()) << format_labels(fixed.labels);
        }
        // Levels between the label and the nearest suggestion give nothing.
        if (d.nearest_above)
          for (int l = d.label + 1; l < *d.nearest_above; ++l) {
            Query between = e;
            between.labels[d.part] = l;
            EXPECT_TRUE(run_query(model, m, between).empty());
          }
      }
      nlohmann::json j = query_to_json(r);
      EXPECT_TRUE(j["empty"].get<bool>());
      EXPECT_TRUE(j.contains("diagnosis"));
    }
}

Candidate candidate_at(std::array<int, kPartCount> level, double height, int cell) {
  Candidate c;
  c.level = level;
  c.height = height;
  c.cell = cell;
  return c;
}

TEST(Query, NearestRankingPutsEveryPartWithinALevelFirst) {
  const Labels asked{1, 1, 1, 1, 1};
  // Total 3 but the right leg 3 levels off (L4 where L1 was asked), and high;
  // total 4 with every part within one level, and low.
  const Candidate far = candidate_at({4, 1, 1, 1, 1}, 10.0, 0);
  const Candidate close = candidate_at({2, 2, 2, 2, 1}, -10.0, 1);
  EXPECT_EQ(level_steps(far.level, asked).total, 3);
  EXPECT_EQ(level_steps(far.level, asked).worst, 3);
  EXPECT_EQ(level_steps(close.level, asked).total, 4);
  EXPECT_EQ(level_steps(close.level, asked).worst, 1);
  EXPECT_EQ(near_class(level_steps(far.level, asked)), 1);
  EXPECT_EQ(near_class(level_steps(close.level, asked)), 0);
  EXPECT_TRUE(nearer_match(close, far, asked));
  EXPECT_FALSE(nearer_match(far, close, asked));
  // L0 parts count nothing: with the right leg unasked both are within a level.
  const Labels no_leg{0, 1, 1, 1, 1};
  EXPECT_EQ(level_steps(far.level, no_leg).total, 0);
  EXPECT_TRUE(nearer_match(far, close, no_leg));
  // Within a class the order is the old one: total, then height, score, cell.
  const Candidate one_off = candidate_at({2, 1, 1, 1, 1}, -20.0, 2);
  EXPECT_TRUE(nearer_match(one_off, close, asked));  // total 1 < 4 despite lower h
  const Candidate twin = candidate_at({1, 2, 1, 1, 1}, -5.0, 3);
  EXPECT_TRUE(nearer_match(twin, one_off, asked));  // same total, higher h
  Candidate tie = twin;
  tie.cell = 4;
  EXPECT_TRUE(nearer_match(twin, tie, asked));
  EXPECT_FALSE(nearer_match(tie, twin, asked));
  EXPECT_FALSE(nearer_match(twin, twin, asked));
  // Both far off: the total decides, then height.
  const Candidate farther = candidate_at({5, 1, 1, 1, 1}, 20.0, 5);
  EXPECT_TRUE(nearer_match(far, farther, asked));
  // Sorting with it gives class 0 (by total, then h) before class 1.
  std::vector<Candidate> list{far, farther, close, one_off, twin};
  std::sort(list.begin(), list.end(), [&](const Candidate& p, const Candidate& q) { return nearer_match(p, q, asked); });
  std::vector<int> order;
  for (const Candidate& c : list) order.push_back(c.cell);
  EXPECT_EQ(order, (std::vector<int>{3, 2, 1, 0, 5}));
}

// Empty queries whose least total level distance is only reached with some
// part more than a level off, while other confident cells have every part
// within a level: the old ranking (total first) put the far-off match first.
// On the fixture's maps (the grid scale, no threshold) and on balanced maps
// at the default threshold; each has hundreds of such label combinations.
void check_nearest_prefers_every_part_within_a_level(const model::PoseModel& model, const PoseMaps& m,
                                                     const Threshold& threshold) {
  const double thr = resolve_threshold(model, threshold);
  int found = 0;
  for (int code = 0; code < 6 * 6 * 6 * 6 * 6 && found < 5; ++code) {
    Labels labels{};
    for (int j = 0, r = code; j < kPartCount; ++j, r /= 6) labels[static_cast<size_t>(j)] = r % 6;
    constexpr int kNone = std::numeric_limits<int>::max();
    int best_total = kNone, best_total_within = kNone;
    bool best_total_within_reached = false;
    for (int c = 0; c < m.grid.cells(); ++c) {
      if (!(m.height(c) >= thr)) continue;
      std::array<int, kPartCount> lv{};
      for (int j = 0; j < kPartCount; ++j) lv[static_cast<size_t>(j)] = m.level[j][static_cast<size_t>(c)];
      const LevelSteps st = level_steps(lv, labels);
      if (st.total < best_total) {
        best_total = st.total;
        best_total_within_reached = false;
      }
      if (st.total == best_total && st.worst <= 1) best_total_within_reached = true;
      if (st.worst <= 1) best_total_within = std::min(best_total_within, st.total);
    }
    // Wanted: no exact answer, the least total only with a part far off, and
    // some cell with every part within a level.
    if (best_total == 0 || best_total_within_reached || best_total_within == kNone) continue;
    ++found;
    SCOPED_TRACE(format_labels(labels));
    Query q;
    q.labels = labels;
    q.threshold = threshold;
    const QueryAnswer a = run_query(model, m, q);
    ASSERT_TRUE(a.empty());
    ASSERT_FALSE(a.nearest.empty());
    EXPECT_EQ(a.nearest_distance, best_total_within);
    EXPECT_GT(a.nearest_distance, best_total);
    for (size_t k = 0; k < a.nearest.size(); ++k) {
      const Candidate& c = a.nearest[k];
      const LevelSteps st = level_steps(c.level, labels);
      EXPECT_EQ(c.rank, static_cast<int>(k) + 1);
      EXPECT_LE(c.worst_steps, 1);
      EXPECT_EQ(c.worst_steps, st.worst);
      EXPECT_EQ(st.total, a.nearest_distance);
      EXPECT_GE(c.height, thr);
      if (k) {
        EXPECT_TRUE(nearer_match(a.nearest[k - 1], c, labels));
      }
    }
    const nlohmann::json j = query_to_json(a);
    EXPECT_EQ(j["nearest_distance"].get<int>(), a.nearest_distance);
    ASSERT_FALSE(j["nearest"].empty());
    EXPECT_EQ(j["nearest"][0]["worst_steps"].get<int>(), a.nearest[0].worst_steps);
  }
  EXPECT_GE(found, 1) << "no query on these maps has the far-off nearest match this test is about";
}

TEST(Query, NearestMatchesOnTheMapsPreferEveryPartWithinALevel) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  check_nearest_prefers_every_part_within_a_level(model, maps_of_model(), Threshold{});
  GridPoseOptions go;
  go.grid = 40;
  const PoseMaps balanced = compute_pose_maps(model, compute_grid_poses(model, go), assign_parts(model.skeleton()),
                                              resolve_base_pose(model, "frame:131_01:10"), MapOptions{});
  check_nearest_prefers_every_part_within_a_level(model, balanced, parse_threshold(std::string(kDefaultThreshold)));
}

TEST(Query, ParsingAndErrors) {
  EXPECT_EQ(parse_labels("L1,L1,L1,L2,L2"), (Labels{1, 1, 1, 2, 2}));
  EXPECT_EQ(parse_labels("{L4, L2, L2, L5, L3}"), (Labels{4, 2, 2, 5, 3}));
  EXPECT_EQ(parse_labels("1,*,L0,any,5"), (Labels{1, 0, 0, 0, 5}));
  EXPECT_EQ(format_labels(Labels{4, 2, 2, 5, 3}), "L4,L2,L2,L5,L3");
  EXPECT_THROW(parse_labels("L1,L1,L1,L2"), Error);
  EXPECT_THROW(parse_labels("L1,L1,L1,L2,L2,L3"), Error);
  EXPECT_THROW(parse_labels("L1,Lx,L1,L2,L2"), Error);
  // One label, as parse_labels reads each item.
  EXPECT_EQ(parse_label("L3"), 3);
  EXPECT_EQ(parse_label(" l2 "), 2);
  EXPECT_EQ(parse_label("4"), 4);
  EXPECT_EQ(parse_label("*"), 0);
  EXPECT_EQ(parse_label("any"), 0);
  EXPECT_EQ(parse_label("Lx"), std::nullopt);
  EXPECT_EQ(parse_label("L-1"), std::nullopt);
  EXPECT_EQ(parse_label(""), std::nullopt);
  EXPECT_EQ(parse_label("L1,L2"), std::nullopt);
  EXPECT_EQ(format_label(4), "L4");
  for (int l = 0; l <= 9; ++l) EXPECT_EQ(parse_label(format_label(l)), l);
  EXPECT_EQ(parse_threshold("p25").kind, Threshold::Kind::Percentile);
  EXPECT_EQ(parse_threshold("-12.5").value, -12.5);
  EXPECT_THROW(parse_threshold("p101"), Error);
  EXPECT_THROW(parse_threshold("high"), Error);
}

TEST(Query, LabelsBeyondTheLevelsAreRejected) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  Query q;
  q.labels = {6, 0, 0, 0, 0};
  EXPECT_THROW(run_query(model, maps_of_model(), q), Error);
  q.labels = {1, 0, 0, 0, 0};
  q.levels = 4;
  EXPECT_THROW(run_query(model, maps_of_model(), q), Error);
  // Percentile thresholds are ordered.
  EXPECT_LT(resolve_threshold(model, parse_threshold("p10")), resolve_threshold(model, parse_threshold("p90")));
}

}  // namespace
}  // namespace posemap::maps
