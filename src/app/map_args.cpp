#include "app/map_args.h"

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>

#include "base/error.h"

namespace posemap::app {

namespace {
// "Query keys: base pose ..." or, without a prefix, "Base pose ...".
std::string help(const std::string& prefix, std::string text) {
  if (prefix.empty() && !text.empty()) text[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(text[0])));
  return prefix + text;
}
}  // namespace

void MapArgs::add_options(CLI::App* cmd, const std::string& prefix, bool base_required) {
  auto* b = cmd->add_option("--base", base, help(prefix, "base pose: frame:CLIP:INDEX, rest, mean or pose:FILE.bvh:FRAME"));
  if (base_required)
    b->required();
  else
    b->capture_default_str();
  cmd->add_option("--grid", grid, help(prefix, "grid points per axis (paper: 100)"))->capture_default_str();
  cmd->add_option("--levels", levels, help(prefix, "number of levels B (paper: 5)"))->capture_default_str();
  cmd->add_option("--parts", parts, help(prefix, "body-part override (JSON, see posemap parts --json)"));
  cmd->add_flag("--keep-heading", keep_heading, help(prefix, "compare poses with the root's heading kept (the paper's behaviour)"));
  cmd->add_option("--normalize", normalize,
                  help(prefix, "level scale: bands at quantiles of the captured poses' distances (balanced), or eq. (10) "
                               "min/max over every grid cell (grid, the paper), over confident cells only "
                               "(confident) or over the training poses (data)"))
      ->capture_default_str();
}

maps::Parts MapArgs::body_parts(const model::PoseModel& model) const {
  maps::Parts p = maps::model_parts(model, parts);
  for (const auto& w : p.warnings) std::fprintf(stderr, "posemap: warning: %s\n", w.c_str());
  return p;
}

maps::GridPoseOptions MapArgs::grid_options() const {
  maps::GridPoseOptions go;
  go.grid = grid;
  go.keep_heading = keep_heading;
  return go;
}

maps::MapOptions MapArgs::map_options() const {
  maps::MapOptions mo;
  mo.levels = levels;
  mo.normalization = maps::parse_normalization(normalize);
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

ComputedMaps compute_maps(const model::PoseModel& model, const MapArgs& a) {
  maps::MapOptions mo = a.map_options();  // option errors before any work
  check_grid_fits(model, a.grid);
  ComputedMaps out{a.body_parts(model), maps::resolve_base_pose(model, a.base), {}};
  out.maps = maps::compute_pose_maps(model, maps::compute_grid_poses(model, a.grid_options()), out.parts, out.base, mo);
  return out;
}

}  // namespace posemap::app
