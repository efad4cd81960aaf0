#include "maps/map_spec.h"

#include <unistd.h>

#include <cmath>

#include "base/error.h"

namespace posemap::maps {

GridPoseOptions MapSpec::grid_options() const {
  GridPoseOptions go;
  go.grid = grid;
  go.keep_heading = keep_heading;
  return go;
}

MapOptions MapSpec::map_options() const {
  MapOptions mo;
  mo.levels = levels;
  mo.normalization = normalization;
  return mo;
}

void check_grid_fits(const model::PoseModel& model, int grid) {
  if (grid < 2) fail("--grid {}: expected at least 2", grid);
  // Every cell's pose is held at once: 3 coordinates per joint and End Site
  // plus h and the five d_j, ×1.5 for the prediction's temporaries.
  const double per_cell = (3.0 * static_cast<double>(model.skeleton().joints.size()) + 12.0) * 8.0 * 1.5;
  const double bytes = per_cell * static_cast<double>(grid) * grid;
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  const double budget = pages > 0 && page > 0 ? 0.5 * static_cast<double>(pages) * static_cast<double>(page) : 4e9;
  if (bytes > budget) {
    const int fits = static_cast<int>(std::sqrt(budget / per_cell));
    fail("--grid {}: the {} poses of the grid need about {:.1f} GB, more than half of this machine's memory "
         "({:.1f} GB); use --grid {} or less",
         grid, static_cast<long long>(grid) * grid, bytes / 1e9, 2 * budget / 1e9, fits);
  }
}

Parts spec_parts(const model::PoseModel& model, const MapSpec& spec) {
  return spec.parts ? *spec.parts : model_parts(model);
}

PoseMaps compute_maps(const model::PoseModel& model, const GridPoses& poses, const MapSpec& spec) {
  if (poses.grid.size != spec.grid || poses.keep_heading != spec.keep_heading)
    fail("compute_maps: grid poses of G = {} (heading {}) for a spec of G = {} (heading {})", poses.grid.size,
         poses.keep_heading ? "kept" : "removed", spec.grid, spec.keep_heading ? "kept" : "removed");
  return compute_pose_maps(model, poses, spec_parts(model, spec), resolve_base_pose(model, spec.base),
                           spec.map_options());
}

PoseMaps compute_maps(const model::PoseModel& model, const MapSpec& spec) {
  const MapOptions mo = spec.map_options();
  check_grid_fits(model, spec.grid);
  // Parts and the base pose first: their errors come before the costly grid.
  const Parts parts = spec_parts(model, spec);
  const BasePose base = resolve_base_pose(model, spec.base);
  return compute_pose_maps(model, compute_grid_poses(model, spec.grid_options()), parts, base, mo);
}

}  // namespace posemap::maps
