// The fast grid path of compute_grid_poses / compute_latent_field (tiled
// prediction in gp/grid_predict.h, decode + FK in the workers) against the
// direct per-point formulas on a model trained on real clips, and its
// independence of the thread count.
#include <gtest/gtest.h>

#include <cmath>

#include "maps/latent_picture.h"
#include "maps/maps_fixture.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"

namespace posemap::maps {
namespace {

TEST(GridPoses, SameMapsAndHeightsWithOneAndTwoThreads) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  Parts parts = assign_parts(model.skeleton());
  BasePose base = resolve_base_pose(model, "frame:131_03:5");
  GridPoseOptions go;
  go.grid = 60;  // 3600 cells: above the one-thread threshold
  go.margin = 0.1;
  go.threads = 1;
  GridPoses one = compute_grid_poses(model, go);
  go.threads = 2;
  GridPoses two = compute_grid_poses(model, go);
  EXPECT_EQ(one.positions, two.positions);
  EXPECT_EQ(one.height, two.height);
  PoseMaps a = compute_pose_maps(model, one, parts, base, 5);
  PoseMaps b = compute_pose_maps(model, two, parts, base, 5);
  for (int j = 0; j < kPartCount; ++j) {
    EXPECT_EQ(a.d[static_cast<size_t>(j)], b.d[static_cast<size_t>(j)]);
    EXPECT_EQ(a.level[static_cast<size_t>(j)], b.level[static_cast<size_t>(j)]);
  }
}

TEST(GridPoses, PositionsAndHeightsMatchTheDirectFormulas) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  for (int G : {2, 7, 50}) {
    SCOPED_TRACE(G);
    GridPoseOptions go;
    go.grid = G;
    go.margin = 0.1;
    GridPoses p = compute_grid_poses(model, go);
    Eigen::MatrixXd X = p.grid.points();
    // Heights: Sgplvm::height per point (|δh| ≤ D/2 |δσ²|/σ², σ² good to ~1e-10).
    Eigen::VectorXd h = model.height(X);
    ASSERT_EQ(p.height.size(), h.size());
    EXPECT_LT((p.height - h).cwiseAbs().maxCoeff(), 1e-9 * model.gp().modelled_features());
    // Positions: the pose of PoseModel::pose_channels at each cell through
    // the same normalisation.
    motion::FrameMatrix rows = model.pose_channels(X);
    double worst = 0;
    for (int c = 0; c < p.grid.cells(); ++c) {
      Eigen::MatrixX3d q = motion::normalized_positions(model.skeleton(), rows.row(c).data(), false);
      for (int k = 0; k < p.joints; ++k)
        for (int a = 0; a < 3; ++a) worst = std::max(worst, std::abs(p.positions(c, 3 * k + a) - q(k, a)));
    }
    EXPECT_LT(worst, 1e-7);  // skeleton units (cm): f agrees to ~1e-12, FK amplifies by the limb lengths
  }
}

TEST(GridPoses, LatentFieldIsTheGridHeight) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  LatentField f = compute_latent_field(model, 64, 0.05);
  Eigen::VectorXd h = model.height(f.grid.points());
  EXPECT_LT((f.height - h).cwiseAbs().maxCoeff(), 1e-9 * model.gp().modelled_features());
  EXPECT_DOUBLE_EQ(f.max, f.height.maxCoeff());
  // Heights are highest on the data: the best training point beats the
  // lowest corner of the widened box.
  Eigen::VectorXd ht = model.height(model.latent());
  EXPECT_GT(ht.maxCoeff(), f.min);
}

}  // namespace
}  // namespace posemap::maps
