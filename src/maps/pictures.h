// Pictures of pose maps: one map per part (grey, dark = different, level
// bands), the overview sheet (latent picture + five maps side by side with
// titles and training points) and query masks.  Rendering only: every input
// comes from pose_maps.h / latent_picture.h / query.h results.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <string>
#include <vector>

#include "base/image.h"
#include "model/pose_model.h"
#include "maps/latent_picture.h"
#include "maps/pose_maps.h"

namespace posemap::maps {

// Maps latent coordinates to pixels of a plot area inside an image, and draws
// the common overlays.  y grows upwards in latent space, downwards in pixels.
struct PlotFrame {
  LatentBox box;
  int left = 0, top = 0, width = 0, height = 0;  // plot area in the image

  Eigen::Vector2d to_pixel(const Eigen::Vector2d& x) const;
  // Draws a G×G grid of colours into the plot area (cell (0,0) bottom-left).
  void draw_cells(Image& image, int grid, const std::vector<Rgb>& colours) const;
  // Draws a G×G field of values, bilinearly interpolated per pixel, through a
  // colour function (smooth pictures at any size).
  template <typename ColourOf>
  void draw_field(Image& image, int grid, const double* values, ColourOf&& colour_of) const {
    for (int py = 0; py < height; ++py) {
      double gy = (grid - 1) * (1.0 - (py + 0.5) / height);
      int y0 = std::min(static_cast<int>(gy), grid - 2);
      double fy = gy - y0;
      for (int px = 0; px < width; ++px) {
        double gx = (grid - 1) * (px + 0.5) / width;
        int x0 = std::min(static_cast<int>(gx), grid - 2);
        double fx = gx - x0;
        const double* r0 = values + static_cast<size_t>(y0) * static_cast<size_t>(grid);
        const double* r1 = r0 + grid;
        double v = (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
                   fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
        image.set(left + px, top + py, colour_of(v));
      }
    }
  }
  // Training points coloured by clip (palette_color(segment)), joined along each clip.
  void draw_training_points(Image& image, const model::PoseModel& model, double radius = 2.5) const;
  // A polyline in latent coordinates (rows of `path`).
  void draw_path(Image& image, const Eigen::MatrixXd& path, Rgb colour, double thickness = 2.0) const;
  // A marker: ring + cross, readable on dark and bright backgrounds.
  void draw_marker(Image& image, const Eigen::Vector2d& x, Rgb colour, double radius = 6.0) const;
  // Axis frame with tick labels of the latent coordinates.
  void draw_axes(Image& image, int text_scale = 1) const;
};

// The latent picture of a field (Fig. 1): the heat map of h(x) with a colour
// bar, the training points coloured by clip and joined along each clip, and a
// legend with the clip names.
struct LatentPictureOptions {
  int size = 640;             // side of the square plot area in pixels
  bool points = true;         // training points, joined along each clip
  bool legend = true;         // clip names beside their colours
  bool colorbar = true;       // h(x) scale
  std::string title = "Latent space: height h(x)";
  // Extra markers (e.g. a path or key points) can be drawn afterwards with
  // PlotFrame above.
};

Image render_latent_picture(const model::PoseModel& model, const LatentField& field,
                            const LatentPictureOptions& options = {});

struct MapPictureOptions {
  int size = 400;        // plot area side in pixels
  bool points = true;    // training points
  bool bands = true;     // quantise into the B levels (false: continuous grey)
  bool base_marker = true;
  std::string title;     // default: "<Part>: similarity to <base>"
};

// One part's pose map: grey levels (dark = different, bright = similar) with a
// small level key L1..LB.
Image render_pose_map(const model::PoseModel& model, const PoseMaps& maps, int part,
                      const MapPictureOptions& options = {});

struct OverviewOptions {
  int panel = 360;      // plot side of each of the six panels
  bool points = true;
  std::string title;    // default names the base pose and the levels
};

// Latent picture + the five maps, 3 × 2, each titled, training points on all.
Image render_overview(const model::PoseModel& model, const PoseMaps& maps, const LatentField& field,
                      const OverviewOptions& options = {});

// A G×G mask (non-zero = inside) as a picture: the region bright over a dimmed
// latent picture, candidates numbered.
Image render_mask(const model::PoseModel& model, const LatentField& field,
                  const std::vector<std::uint8_t>& mask, const std::vector<Eigen::Vector2d>& candidates,
                  int size = 480, const std::string& title = {});

}  // namespace posemap::maps
