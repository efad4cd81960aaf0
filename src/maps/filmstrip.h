// Stick figures without Blender: a row (or rows) of poses, each
// in its own cell centred on its root, bones coloured by body part (parts.h),
// the floor drawn and feet in contact marked.
//
// Views are found from the figure, not the file's axes: "side" looks along
// the hips' left-right axis (so a walk goes left to right), "front" along the
// facing direction, "top" down the up axis.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include "base/image.h"
#include "maps/parts.h"
#include "motion/metrics.h"
#include "motion/skeleton.h"

namespace posemap::maps {

enum class View { Side, Front, Top };
View parse_view(const std::string& text);  // side | front | top; throws Error

// The colour of each body part's bones (Okabe-Ito: vermillion, blue, orange,
// sky blue, grey-black).
Rgb part_colour(int part);

struct FilmstripOptions {
  View view = View::Side;
  int cell = 180;                 // cell height in pixels (width 0.6 × that)
  int columns = 10;               // cells per row before wrapping
  std::string title;              // drawn above the cells when not empty
  std::vector<std::string> labels;              // one per pose (optional)
  std::vector<std::vector<bool>> contact;       // [leg][pose], optional
  std::optional<double> floor;                  // default: the lowest foot point of the poses
};

// Poses are rows of BVH channels on `skeleton`.  Throws Error for no poses or
// a row of the wrong length.
Image render_poses(const motion::Skeleton& skeleton, const motion::FrameMatrix& poses, const Parts& parts,
                   const motion::Figure& figure, const FilmstripOptions& options = {});

}  // namespace posemap::maps
