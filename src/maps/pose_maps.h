// Pose maps (method.md §4): for each body part j and every grid point x of the
// latent box, how far the pose f(x) is from a base pose:
//   d_j(x) = Σ_{k∈K_j} ‖P_k − P'_k(x)‖²                         (eq. 9)
//   b_j(x) = 255 · (max d_j − d_j(x)) / (max d_j − min d_j)      (eq. 10)
// so b is dark (0) where the pose differs most and bright (255) where it is
// most similar; level L (1..B) holds (L−1)·256/B ≤ b < L·256/B.
//
// Joint positions are taken with the root at the origin and, unless
// keep_heading, the root's heading removed: the twist of the pelvis's world
// rotation about the vertical Y axis (swing-twist decomposition).  The "root" here is the pelvis: the first joint, walking down from
// the skeleton root, with two or more children (Bandai's constant joint_Root
// is skipped so its moving child Hips is used).
//
// The work is split so a server can reuse the expensive part: grid poses
// (prediction + FK of every grid point) do not depend on the base pose or the
// parts; maps from them cost a few passes over the grid.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "model/pose_model.h"
#include "motion/fk_runtime.h"
#include "maps/parts.h"
#include "motion/skeleton.h"

namespace posemap::maps {

// ---- the latent grid ------------------------------------------------------

struct LatentBox {
  double x0 = 0, x1 = 1;  // first latent axis, min..max
  double y0 = 0, y1 = 1;  // second latent axis
};

// The box of the training latent points (method.md §4 step 1), widened on
// each side by `margin` × its extent (0: exactly min..max).  Needs q = 2
// (throws Error otherwise).  A degenerate axis gets a unit extent.
LatentBox latent_box(const model::PoseModel& model, double margin = 0.0);

// G×G points spanning the box, corners included.  Cell (ix, iy) is at
//   x = x0 + ix·(x1−x0)/(G−1),  y = y0 + iy·(y1−y0)/(G−1)
// and is stored at index iy·G + ix (row iy = 0 is the bottom, y0).
struct Grid {
  LatentBox box;
  int size = 100;  // G ≥ 2

  int cells() const { return size * size; }
  int index(int ix, int iy) const { return iy * size + ix; }
  Eigen::Vector2d point(int ix, int iy) const;
  Eigen::Vector2d point(int cell) const { return point(cell % size, cell / size); }
  Eigen::MatrixXd points() const;  // cells() × 2, in index order
  // Nearest cell to a latent point (clamped to the box).
  int nearest_cell(const Eigen::Vector2d& x) const;
};

Grid make_grid(const model::PoseModel& model, int size, double margin = 0.0);  // throws for size < 2

// ---- normalised joint positions -----------------------------------------

// pelvis_joint and normalized_positions: motion/fk_runtime.h.

// ---- base pose specs ------------------------------------------------------
//   frame:CLIP:INDEX     training frame INDEX (0-based, negative from the end)
//                        of the clip named CLIP in the model (or its 0-based
//                        segment number); the pose is its reconstruction f(x_i)
//   rest                 all rotations zero, OFFSETs only
//   mean                 the mean pose μ of the model's features
//   pose:FILE.bvh:FRAME  frame FRAME (0-based) of a BVH on the model's
//                        skeleton; placed in latent space by the inverse mapping

struct BasePose {
  std::string spec;                       // as given
  std::string description;                // "walk frame 0 (training row 0)", ...
  Eigen::RowVectorXd channels;            // one BVH channel row on the model's skeleton
  std::optional<Eigen::Vector2d> latent;  // where it sits (frame, pose); none for rest, mean
  int training_row = -1;                  // for frame: specs
};

// Training row of frame:CLIP:INDEX; throws Error naming the clip names or the
// valid index range.
int training_row(const model::PoseModel& model, std::string_view clip, int index);

// Parses and resolves a base pose spec (throws Error with the accepted forms).
BasePose resolve_base_pose(const model::PoseModel& model, std::string_view spec);

// ---- grid poses and maps -------------------------------------------------

struct GridPoses {
  Grid grid;
  bool keep_heading = false;
  int joints = 0;
  Eigen::MatrixXd positions;  // cells() × 3·joints, normalised (x, y, z per joint)
  Eigen::VectorXd height;     // h(x) per cell (method.md §3)
};

struct GridPoseOptions {
  int grid = 100;
  double margin = 0.0;
  bool keep_heading = false;
  bool with_height = true;  // also h(x) per cell (the costly σ²(x); maps alone do not need it)
  int threads = 0;  // 0: std::thread::hardware_concurrency(), at most 4
};

// Batched prediction (matrix products) and FK of every grid point.
GridPoses compute_grid_poses(const model::PoseModel& model, const GridPoseOptions& options = {});

// How d_j becomes the brightness b_j and the level (eq. 10 and its variants):
//   Balanced   (the default) bands at quantiles of the captured poses: the
//              distances d_j(f(x_i)) of the reconstructed training poses
//              give B+1 knots q_0..q_B (q_k = the k/B quantile), and b is
//              piecewise linear in d through (q_k, 256·(B−k)/B), clamped to
//              0..255.  So each level holds 1/B of the captured poses: L1 =
//              the most different fifth, L5 the most similar fifth (B = 5),
//              and a grid cell beyond every captured pose is L1 or L5.
//              Eq. (10) stretched over the whole grid lets the low-confidence
//              background (poses up to 4× farther than any captured one on
//              CMU clips) take most of the scale, so real poses all land in
//              the bright bands and "very different" never answers.
//   Grid       eq. (10) over every grid cell (method.md §4 as written, the
//              paper-exact option).
//   Confident  eq. (10) over the cells with h(x) at least the
//              `confident_percentile`-th percentile of the training points'
//              heights; cells outside are clamped to 0..255.
//   Data       eq. (10) over the reconstructed training poses f(x_i): "very
//              different" means as different as the most different captured
//              pose; cells beyond are clamped.
enum class Normalization { Balanced, Grid, Confident, Data };
Normalization parse_normalization(std::string_view text);  // "balanced" | "grid" | "confident" | "data"; throws Error
std::string_view normalization_name(Normalization n);

struct MapOptions {
  int levels = 5;
  Normalization normalization = Normalization::Balanced;
  double confident_percentile = 5.0;
};

struct PoseMaps {
  Grid grid;
  int levels = 5;        // B_p
  bool keep_heading = false;
  Normalization normalization = Normalization::Balanced;
  std::array<double, kPartCount> norm_min{}, norm_max{};  // the min and max of d_j eq. (10) used
  // The d_j of every level boundary: knots[j][k] is where b = 256·(B−k)/B
  // (k = 0..B; linear in d between knots).  Two knots for the eq. (10)
  // variants (norm_min, norm_max), B+1 for Balanced.
  std::array<std::vector<double>, kPartCount> knots;
  BasePose base;
  Parts parts;
  std::array<std::vector<double>, kPartCount> d;    // eq. (9), per cell, skeleton units²
  std::array<std::vector<double>, kPartCount> b;    // eq. (10), 0..255 (255 where d is constant)
  std::array<std::vector<int>, kPartCount> level;   // 1..levels per cell
  Eigen::VectorXd height;                           // h(x) per cell
  // The levels of the captured poses: the reconstructed training poses
  // f(x_i) on the same scale, one row per training point (so a query can say
  // whether its combination of levels was ever captured).
  std::vector<std::array<int, kPartCount>> captured_level;
};

// Level 1..levels of a brightness b (0..255) (method.md §4 step 7).
int level_of(double b, int levels);

// The brightness b (0..255) of a distance d on a part's scale (the maps'
// knots), so a pose computed anywhere gets the level the maps would give it.
double brightness_of(const std::vector<double>& knots, int levels, double d);

// The B+1 balanced knots from the captured poses' distances (quantiles k/B,
// linear between order statistics).
std::vector<double> quantile_knots(std::vector<double> distances, int levels);

// Maps from precomputed grid poses.  Throws Error for levels < 1 or > 256.
PoseMaps compute_pose_maps(const model::PoseModel& model, const GridPoses& poses, const Parts& parts,
                           const BasePose& base, int levels = 5);

PoseMaps compute_pose_maps(const model::PoseModel& model, const GridPoses& poses, const Parts& parts,
                           const BasePose& base, const MapOptions& options);

// The whole job in one call: grid poses + maps.
PoseMaps compute_pose_maps(const model::PoseModel& model, const Parts& parts, const BasePose& base,
                           int levels = 5, const GridPoseOptions& options = {});

// maps.json: {"format": "posemap-maps", "version": 1, "grid": G, "box": {...},
//  "levels": B, "keep_heading": ..., "base": {...}, "parts": {...},
//  "height": [cells], "maps": {"right_leg": {"d": [cells], "b": [cells],
//  "level": [cells], "d_min", "d_max"}, ...}} (docs/maps-and-synthesis.md).
nlohmann::json maps_to_json(const PoseMaps& maps, const motion::Skeleton& skeleton,
                            bool include_grids = true);
nlohmann::json box_to_json(const LatentBox& box);
// "grid", "box" and "layout" (how a cell index maps to a latent point) into j.
void put_grid_json(nlohmann::json& j, const Grid& grid);

}  // namespace posemap::maps
