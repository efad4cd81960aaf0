// The latent picture (Fig. 1 of the paper, method.md §3): the height
// h(x) = −D/2 ln σ²(x) − ½‖x‖² over the latent box as a heat map with a colour
// bar, the training points coloured by clip and joined along each clip, and a
// legend with the clip names.  Also the drawing helpers the pose maps and the
// overview sheet share (maps/pictures.h).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>

#include "base/image.h"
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

struct LatentPictureOptions {
  int size = 640;             // side of the square plot area in pixels
  bool points = true;         // training points, joined along each clip
  bool legend = true;         // clip names beside their colours
  bool colorbar = true;       // h(x) scale
  std::string title = "Latent space: height h(x)";
  // Extra markers (e.g. a path or key points) can be drawn afterwards with
  // PlotFrame from maps/pictures.h.
};

Image render_latent_picture(const model::PoseModel& model, const LatentField& field,
                            const LatentPictureOptions& options = {});

// --values FILE.json: {"format": "posemap-latent", "version": 1, "grid": G,
//  "box": {...}, "height": [cells], "min", "max",
//  "points": [[x, y]...], "clips": [{"name", "first_row", "rows"}...]}.
nlohmann::json latent_field_to_json(const model::PoseModel& model, const LatentField& field);

}  // namespace posemap::maps
