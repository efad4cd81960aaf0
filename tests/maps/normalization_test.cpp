// Where eq. (10) takes its range: `data` normalisation puts the range of the
// reconstructed training poses at 0..255 (the most different training pose
// is b = 0, the nearest b = 255, checked with the motion layer's own FK), and
// clamps grid cells beyond it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "base/error.h"
#include "maps/maps_fixture.h"
#include "maps/pose_maps.h"
#include "motion/fk.h"

namespace posemap::maps {
namespace {

using testing::reference_positions;

TEST(Normalization, DataRangeIsTheTrainingPosesRange) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  Parts parts = assign_parts(model.skeleton());
  BasePose base = resolve_base_pose(model, "frame:131_01:3");
  GridPoseOptions go;
  go.grid = 30;
  GridPoses poses = compute_grid_poses(model, go);
  MapOptions mo;
  mo.normalization = Normalization::Data;
  PoseMaps m = compute_pose_maps(model, poses, parts, base, mo);
  PoseMaps g = compute_pose_maps(model, poses, parts, base, MapOptions{});
  // Independent d_j of every training pose f(x_i).
  motion::FrameMatrix rows = model.pose_channels(model.latent());
  auto ref = reference_positions(model.skeleton(), base.channels.data());
  for (int j = 0; j < kPartCount; ++j) {
    SCOPED_TRACE(part_key(j));
    const auto ju = static_cast<size_t>(j);
    double lo = 1e300, hi = -1e300;
    for (Eigen::Index r = 0; r < rows.rows(); ++r) {
      auto pos = reference_positions(model.skeleton(), rows.row(r).data());
      double s = 0;
      for (int k : parts.joints[ju]) s += (pos[static_cast<size_t>(k)] - ref[static_cast<size_t>(k)]).squaredNorm();
      lo = std::min(lo, s);
      hi = std::max(hi, s);
    }
    ASSERT_GT(hi, lo);
    EXPECT_NEAR(m.norm_min[ju], lo, 1e-6 * hi + 1e-9);
    EXPECT_NEAR(m.norm_max[ju], hi, 1e-6 * hi);
    // b from the data range, clamped: a cell beyond the most different
    // training pose is 0, and the raw d is the same as with grid
    // normalisation.
    for (int c = 0; c < m.grid.cells(); ++c) {
      const auto cu = static_cast<size_t>(c);
      double d = m.d[ju][cu];
      EXPECT_DOUBLE_EQ(d, g.d[ju][cu]);
      double want = std::clamp(255.0 * (hi - d) / (hi - lo), 0.0, 255.0);
      EXPECT_NEAR(m.b[ju][cu], want, 1e-6 * 255.0);
      EXPECT_EQ(m.level[ju][cu], level_of(m.b[ju][cu], 5));
    }
  }
  EXPECT_EQ(parse_normalization("data"), Normalization::Data);
  EXPECT_EQ(normalization_name(Normalization::Data), "data");
  EXPECT_THROW(parse_normalization("training"), Error);
}

}  // namespace
}  // namespace posemap::maps
