// One recipe for a set of pose maps (method.md §4): the base pose, the grid,
// the levels B, the body parts, whether the root's heading is kept and the
// normalisation of eq. (10).  `posemap maps`, `query`, `synth`'s query keys,
// `demo` and the studio server all describe their maps with a MapSpec and
// compute them with compute_maps, so the same options give the same maps.
#pragma once

#include <optional>
#include <string>

#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "maps/query.h"
#include "model/pose_model.h"

namespace posemap::maps {

struct MapSpec {
  std::string base{kDefaultBase};  // base pose spec (resolve_base_pose)
  int grid = kDefaultGrid;
  int levels = kDefaultLevels;
  bool keep_heading = false;
  Normalization normalization = parse_normalization(kDefaultNormalization);
  std::optional<Parts> parts;  // none: the model's automatic parts (model_parts)

  GridPoseOptions grid_options() const;
  MapOptions map_options() const;
};

// Throws Error, before any work, when the grid's poses would not fit in half
// of the machine's memory (maps --grid 4096 once ran 191 s to die), or for a
// grid below 2.
void check_grid_fits(const model::PoseModel& model, int grid);

// The spec's parts: its override, or the model's automatic ones.
Parts spec_parts(const model::PoseModel& model, const MapSpec& spec);

// Parts, base pose, grid poses and eqs. (9)-(10) as `spec` says.
PoseMaps compute_maps(const model::PoseModel& model, const MapSpec& spec);
// The same on grid poses computed already (their grid and heading must be the
// spec's: a cache of grid poses, or maps at several levels on one grid).
PoseMaps compute_maps(const model::PoseModel& model, const GridPoses& poses, const MapSpec& spec);

}  // namespace posemap::maps
