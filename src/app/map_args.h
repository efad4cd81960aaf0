// The options that choose the pose maps a command works on (maps, query and
// synth's query keys): base pose, grid, levels, body parts, heading and the
// normalisation of eq. (10).  One definition, so their names, defaults and
// help read the same everywhere.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "model/pose_model.h"
#include "maps/map_spec.h"
#include "maps/parts.h"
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
  // The maps these options choose, for maps::compute_maps.  Throws Error,
  // before any costly work, for an unknown normalisation, a grid that would
  // not fit in memory or a bad parts file; the parts' warnings go to stderr.
  maps::MapSpec spec(const model::PoseModel& model) const;
};

}  // namespace posemap::app
