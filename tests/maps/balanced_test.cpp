// The balanced level scale (the default): bands at quantiles of the captured
// poses' distances.  Checked on a model trained on real CMU clips with a
// walking base, against an independent computation: the motion layer's FK of
// every reconstructed training pose gives the quantile knots, and the FK of a
// query answer's own pose f(x) gives its distance, hence its levels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "maps/maps_fixture.h"
#include "maps/pose_maps.h"
#include "maps/query.h"

namespace posemap::maps {
namespace {

using testing::reference_positions;

constexpr int kLevels = 5;

struct Reference {
  std::array<std::vector<double>, kPartCount> knots;  // independent quantiles
  std::vector<Eigen::Vector3d> base;
};

double part_distance(const Parts& parts, int j, const std::vector<Eigen::Vector3d>& pose,
                     const std::vector<Eigen::Vector3d>& base) {
  double s = 0;
  for (int k : parts.joints[static_cast<size_t>(j)])
    s += (pose[static_cast<size_t>(k)] - base[static_cast<size_t>(k)]).squaredNorm();
  return s;
}

// The level a distance has on the reference scale: L = B − (number of
// interior knots at or below d), i.e. the band of the captured poses' order.
int reference_level(const std::vector<double>& knots, double d) {
  int below = 0;
  for (size_t k = 1; k + 1 < knots.size(); ++k) below += d >= knots[k];
  return kLevels - below;
}

Reference reference_scale(const model::PoseModel& model, const Parts& parts, const BasePose& base) {
  Reference r;
  r.base = reference_positions(model.skeleton(), base.channels.data());
  motion::FrameMatrix rows = model.pose_channels(model.latent());
  std::array<std::vector<double>, kPartCount> d;
  for (Eigen::Index i = 0; i < rows.rows(); ++i) {
    auto pos = reference_positions(model.skeleton(), rows.row(i).data());
    for (int j = 0; j < kPartCount; ++j) d[static_cast<size_t>(j)].push_back(part_distance(parts, j, pos, r.base));
  }
  for (int j = 0; j < kPartCount; ++j) {
    auto v = d[static_cast<size_t>(j)];
    std::sort(v.begin(), v.end());
    for (int k = 0; k <= kLevels; ++k) {
      double pos = static_cast<double>(k) / kLevels * static_cast<double>(v.size() - 1);
      auto i = static_cast<size_t>(std::floor(pos));
      size_t i2 = std::min(i + 1, v.size() - 1);
      r.knots[static_cast<size_t>(j)].push_back(v[i] + (pos - static_cast<double>(i)) * (v[i2] - v[i]));
    }
  }
  return r;
}

// Levels of the pose at latent point x, recomputed from scratch.
std::array<int, kPartCount> levels_at(const model::PoseModel& model, const Parts& parts, const Reference& ref,
                                      const Eigen::Vector2d& x) {
  Eigen::MatrixXd X(1, 2);
  X << x.x(), x.y();
  motion::FrameMatrix row = model.pose_channels(X);
  auto pos = reference_positions(model.skeleton(), row.row(0).data());
  std::array<int, kPartCount> out{};
  for (int j = 0; j < kPartCount; ++j)
    out[static_cast<size_t>(j)] = reference_level(ref.knots[static_cast<size_t>(j)], part_distance(parts, j, pos, ref.base));
  return out;
}

// quantile_knots places only the order statistics it needs; its knots are
// the ones a full sort gives, exactly, with ties, few values and odd sizes.
TEST(BalancedLevels, QuantileKnotsAreTheSortedValuesInterpolated) {
  std::uint64_t state = 12345;
  auto next = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 33);
  };
  for (size_t n : {1u, 2u, 3u, 7u, 10u, 101u, 1000u, 4097u}) {
    for (int levels : {1, 2, 5, 8, 13}) {
      std::vector<double> v(n);
      for (double& x : v) x = n > 50 && next() < 1e9 ? 42.0 : std::fmod(next(), 997.0);  // ties at 42
      std::vector<double> sorted = v;
      std::sort(sorted.begin(), sorted.end());
      std::vector<double> q = quantile_knots(v, levels);
      ASSERT_EQ(q.size(), static_cast<size_t>(levels + 1));
      for (int k = 0; k <= levels; ++k) {
        const double pos = static_cast<double>(k) / levels * static_cast<double>(n - 1);
        const auto i = static_cast<size_t>(std::floor(pos));
        const size_t j = std::min(i + 1, n - 1);
        EXPECT_EQ(q[static_cast<size_t>(k)], sorted[i] + (pos - static_cast<double>(i)) * (sorted[j] - sorted[i]))
            << "n " << n << ", levels " << levels << ", knot " << k;
      }
    }
  }
}

TEST(BalancedLevels, EachLevelHoldsItsShareOfTheCapturedPoses) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  Parts parts = assign_parts(model.skeleton());
  BasePose base = resolve_base_pose(model, "frame:131_01:10");  // walking
  GridPoseOptions go;
  go.grid = 40;
  PoseMaps m = compute_pose_maps(model, compute_grid_poses(model, go), parts, base, MapOptions{});
  ASSERT_EQ(m.normalization, Normalization::Balanced);
  Reference ref = reference_scale(model, parts, base);
  const auto n = static_cast<double>(model.latent().rows());
  for (int j = 0; j < kPartCount; ++j) {
    SCOPED_TRACE(part_key(j));
    const auto ju = static_cast<size_t>(j);
    ASSERT_EQ(m.knots[ju].size(), static_cast<size_t>(kLevels + 1));
    for (int k = 0; k <= kLevels; ++k)
      EXPECT_NEAR(m.knots[ju][static_cast<size_t>(k)], ref.knots[ju][static_cast<size_t>(k)], 1e-6 * ref.knots[ju].back() + 1e-9);
    // Every level holds about 1/B of the captured poses (ties aside): the
    // levels of the training poses on the maps' own scale.
    std::array<int, kLevels + 1> count{};
    motion::FrameMatrix rows = model.pose_channels(model.latent());
    for (Eigen::Index i = 0; i < rows.rows(); ++i) {
      auto pos = reference_positions(model.skeleton(), rows.row(i).data());
      ++count[static_cast<size_t>(level_of(brightness_of(m.knots[ju], kLevels, part_distance(parts, j, pos, ref.base)), kLevels))];
    }
    for (int L = 1; L <= kLevels; ++L) EXPECT_NEAR(count[static_cast<size_t>(L)] / n, 1.0 / kLevels, 2.0 / n + 0.02) << "L" << L;
    // Cells beyond every captured pose are clamped to the end bands, and b
    // falls as d grows.
    for (int c = 0; c < m.grid.cells(); ++c) {
      const double d = m.d[ju][static_cast<size_t>(c)];
      if (d >= m.knots[ju].back()) {
        EXPECT_EQ(m.level[ju][static_cast<size_t>(c)], 1);
      }
      if (d <= m.knots[ju].front()) {
        EXPECT_EQ(m.level[ju][static_cast<size_t>(c)], kLevels);
      }
    }
    EXPECT_GE(brightness_of(m.knots[ju], kLevels, 0.25 * ref.knots[ju][2]), brightness_of(m.knots[ju], kLevels, ref.knots[ju][2]));
  }
}

TEST(BalancedLevels, AnswersHaveTheAskedLevelsRecomputedFromTheirPose) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  Parts parts = assign_parts(model.skeleton());
  BasePose base = resolve_base_pose(model, "frame:131_01:10");
  GridPoseOptions go;
  go.grid = kDefaultGrid;
  PoseMaps m = compute_pose_maps(model, compute_grid_poses(model, go), parts, base, MapOptions{});
  Reference ref = reference_scale(model, parts, base);
  // The paper's two queries and labels read off a few training poses (so
  // some answer), with the default threshold.
  std::vector<Labels> queries = {parse_labels("L1,L1,L1,L2,L2"), parse_labels("L4,L2,L2,L5,L3")};
  // Labels of a few confident cells (so these answer), spread over the grid.
  const double thr = resolve_threshold(model, parse_threshold(std::string(kDefaultThreshold)));
  std::vector<int> confident;
  for (int c = 0; c < m.grid.cells(); ++c)
    if (m.height(c) >= thr) confident.push_back(c);
  ASSERT_GE(confident.size(), 4u);
  for (size_t k = 0; k < 4; ++k) {
    const int cell = confident[k * (confident.size() - 1) / 3];
    Labels l{};
    for (int j = 0; j < kPartCount; ++j) l[static_cast<size_t>(j)] = m.level[static_cast<size_t>(j)][static_cast<size_t>(cell)];
    queries.push_back(l);
  }
  int answered = 0, checked = 0;
  for (const Labels& labels : queries) {
    SCOPED_TRACE(format_labels(labels));
    Query q{labels, kLevels, parse_threshold(std::string(kDefaultThreshold))};
    QueryAnswer a = run_query(model, m, q);
    answered += !a.empty();
    // Exact answers: every labelled part has the asked level.  Nearest
    // matches: their levels are the ones reported, nearest_distance steps off.
    const auto& list = a.empty() ? a.nearest : a.candidates;
    ASSERT_FALSE(list.empty());
    for (const Candidate& c : list) {
      auto lv = levels_at(model, parts, ref, c.x);
      int steps = 0;
      for (int j = 0; j < kPartCount; ++j) {
        const auto ju = static_cast<size_t>(j);
        EXPECT_EQ(lv[ju], c.level[ju]) << part_key(j) << " at (" << c.x.x() << ", " << c.x.y() << ")";
        if (labels[ju]) steps += std::abs(lv[ju] - labels[ju]);
      }
      EXPECT_EQ(steps, a.empty() ? a.nearest_distance : 0);
      ++checked;
    }
  }
  EXPECT_GE(answered, 4);
  EXPECT_GE(checked, 6);
}

}  // namespace
}  // namespace posemap::maps

namespace posemap::maps {
namespace {

// captured_matches counts the reconstructed training poses with the asked
// levels; recomputed here with the motion layer's FK and the independent
// quantiles.  The paper's two queries are counted too: on this model (as on
// every shared rig, docs/method.md §5) few or no captured poses have their
// combination of levels.
TEST(BalancedLevels, CapturedMatchesCountTheTrainingPosesWithTheAskedLevels) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  Parts parts = assign_parts(model.skeleton());
  BasePose base = resolve_base_pose(model, "frame:131_01:10");
  GridPoseOptions go;
  go.grid = 40;
  PoseMaps m = compute_pose_maps(model, compute_grid_poses(model, go), parts, base, MapOptions{});
  Reference ref = reference_scale(model, parts, base);
  ASSERT_EQ(m.captured_level.size(), static_cast<size_t>(model.latent().rows()));
  std::vector<std::array<int, kPartCount>> levels;
  for (Eigen::Index i = 0; i < model.latent().rows(); ++i)
    levels.push_back(levels_at(model, parts, ref, model.latent().row(i).transpose()));
  std::vector<Labels> queries = {parse_labels("L1,L1,L1,L2,L2"), parse_labels("L4,L2,L2,L5,L3"),
                                 parse_labels("L0,L0,L0,L0,L5"), levels[5], levels[40]};
  for (const Labels& labels : queries) {
    SCOPED_TRACE(format_labels(labels));
    int want = 0;
    for (const auto& lv : levels) {
      bool all = true;
      for (int j = 0; j < kPartCount; ++j)
        if (labels[static_cast<size_t>(j)] && lv[static_cast<size_t>(j)] != labels[static_cast<size_t>(j)]) all = false;
      want += all;
    }
    QueryAnswer a = run_query(model, m, Query{labels, kLevels, parse_threshold("none")});
    EXPECT_EQ(a.captured_matches, want);
    EXPECT_EQ(query_to_json(a)["captured_matches"].get<int>(), want);
    ASSERT_EQ(a.captured.size(), static_cast<size_t>(want));
    for (size_t k = 0; k < a.captured.size(); ++k) {
      const auto& p = a.captured[k];
      EXPECT_EQ(training_row(model, p.clip, p.index), p.row);
      EXPECT_EQ((p.x - model.latent().row(p.row).transpose()).norm(), 0.0);
      if (k) {
        EXPECT_GE(a.captured[k - 1].height, p.height);
      }
      // Its levels, recomputed from its decoded pose, are the ones asked.
      for (int j = 0; j < kPartCount; ++j)
        if (labels[static_cast<size_t>(j)]) {
          EXPECT_EQ(levels[static_cast<size_t>(p.row)][static_cast<size_t>(j)], labels[static_cast<size_t>(j)]);
        }
    }
    if (want == 0) {
      EXPECT_NE(a.message.find("captured"), std::string::npos) << a.message;
    }
  }
  // A training pose's own levels are captured at least once.
  EXPECT_GE(run_query(model, m, Query{levels[5], kLevels, {}}).captured_matches, 1);
}

}  // namespace
}  // namespace posemap::maps
