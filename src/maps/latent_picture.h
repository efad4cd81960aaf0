// The latent field (Fig. 1 of the paper, method.md §3): the height
// h(x) = −D/2 ln σ²(x) − ½‖x‖² over the latent box on a grid, and its JSON.
// Its picture (a heat map with a colour bar, the training points coloured by
// clip and a legend) is drawn by render_latent_picture in maps/pictures.h.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>

#include "model/pose_model.h"
#include "maps/pose_maps.h"

namespace posemap::maps {

struct LatentField {
  Grid grid;
  Eigen::VectorXd height;  // h(x) per cell, index iy·G + ix (see Grid)
  double min = 0, max = 0;
};

// h(x) on a G×G grid over the training box widened by `margin` (batched).
LatentField compute_latent_field(const model::PoseModel& model, int grid = 100, double margin = 0.0);
// The same from heights already computed on a grid (e.g. GridPoses::height).
LatentField latent_field_from(const Grid& grid, const Eigen::VectorXd& height);

// --values FILE.json: {"format": "posemap-latent", "version": 1, "grid": G,
//  "box": {...}, "height": [cells], "min", "max",
//  "points": [[x, y]...], "clips": [{"name", "first_row", "rows"}...]}.
nlohmann::json latent_field_to_json(const model::PoseModel& model, const LatentField& field);

}  // namespace posemap::maps
