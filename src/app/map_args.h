// The options that choose the pose maps a command works on (maps, query and
// synth's query keys): base pose, grid, levels, body parts, heading and the
// normalisation of eq. (10).  One definition, so their names, defaults and
// help read the same everywhere.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "model/pose_model.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "maps/query.h"

namespace posemap::app {

struct MapArgs {
  std::string base{maps::kDefaultBase};
  std::string parts;  // JSON override file; empty: automatic
  int grid = maps::kDefaultGrid;
  int levels = maps::kDefaultLevels;
  bool keep_heading = false;
  std::string normalize{maps::kDefaultNormalization};

  // Registers --base, --grid, --levels, --parts, --keep-heading and
  // --normalize on `cmd`; `prefix` starts every help text (e.g. "Query
  // keys: "); a required --base has no default.
  void add_options(CLI::App* cmd, const std::string& prefix, bool base_required);
  // The body parts: automatic, or the override file (warnings to stderr).
  maps::Parts body_parts(const model::PoseModel& model) const;
  maps::GridPoseOptions grid_options() const;
  maps::MapOptions map_options() const;  // throws Error for an unknown normalisation
};

struct ComputedMaps {
  maps::Parts parts;
  maps::BasePose base;
  maps::PoseMaps maps;
};
// Parts, base pose, grid poses and eqs. (9)-(10) as `a` says.
// Throws Error, before any work, when the grid's poses would not fit in
// half of the machine's memory (maps --grid 4096 once ran 191 s to die).
void check_grid_fits(const model::PoseModel& model, int grid);

ComputedMaps compute_maps(const model::PoseModel& model, const MapArgs& a);

}  // namespace posemap::app
