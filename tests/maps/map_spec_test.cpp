// maps::MapSpec and compute_maps: the one maps recipe every command and the
// server use gives what the steps it replaces gave (parts, base pose, grid
// poses with the spec's heading, eqs. 9-10 on the spec's scale), and refuses
// grid poses of another grid or heading and grids that cannot fit.
#include <gtest/gtest.h>

#include "base/error.h"
#include "maps/map_spec.h"
#include "maps/maps_fixture.h"

namespace posemap::maps {
namespace {

TEST(MapSpec, ComputeMapsIsTheStepsItReplaces) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  MapSpec spec;
  spec.base = "frame:131_01:3";
  spec.grid = 20;
  spec.levels = 4;
  spec.keep_heading = true;
  spec.normalization = Normalization::Data;
  const PoseMaps m = compute_maps(model, spec);
  EXPECT_TRUE(m.keep_heading);
  EXPECT_EQ(m.levels, 4);
  EXPECT_EQ(m.grid.size, 20);
  EXPECT_EQ(m.normalization, Normalization::Data);
  EXPECT_EQ(m.base.training_row, training_row(model, "131_01", 3));

  GridPoseOptions go;
  go.grid = 20;
  go.keep_heading = true;
  MapOptions mo;
  mo.levels = 4;
  mo.normalization = Normalization::Data;
  const PoseMaps by_steps = compute_pose_maps(model, compute_grid_poses(model, go), model_parts(model),
                                              resolve_base_pose(model, "frame:131_01:3"), mo);
  for (int p = 0; p < kPartCount; ++p) EXPECT_EQ(m.level[p], by_steps.level[p]) << part_key(p);

  // The heading matters: removed, some level changes.
  MapSpec removed = spec;
  removed.keep_heading = false;
  const PoseMaps r = compute_maps(model, removed);
  bool differs = false;
  for (int p = 0; p < kPartCount; ++p) differs = differs || r.d[p] != m.d[p];
  EXPECT_TRUE(differs);
}

TEST(MapSpec, RefusesGridPosesOfAnotherRecipeAndGridsThatDoNotFit) {
  POSEMAP_REQUIRE_MOCAP();
  const model::PoseModel& model = testing::cmu_model();
  MapSpec spec;
  spec.grid = 12;
  GridPoseOptions go;
  go.grid = 10;
  const GridPoses poses = compute_grid_poses(model, go);
  EXPECT_THROW(compute_maps(model, poses, spec), Error);
  spec.grid = 10;
  spec.keep_heading = true;
  EXPECT_THROW(compute_maps(model, poses, spec), Error);
  spec.keep_heading = false;
  EXPECT_EQ(compute_maps(model, poses, spec).grid.size, 10);
  EXPECT_THROW(check_grid_fits(model, 1), Error);
  EXPECT_THROW(check_grid_fits(model, 1000000), Error);
}

}  // namespace
}  // namespace posemap::maps
