// Target-pose query (method.md §5, eqs. 11-12): φ = [D_L, B_p, h] with one
// label per part (order: right leg, left leg, right arm, left arm, body;
// L0 = any, L1 = very different .. LB = very similar), the number of levels
// and a height threshold.  The answer is the set of grid cells whose level
// equals every non-L0 label and whose h(x) ≥ threshold; its connected regions
// give the candidates, ranked by height, then by I(φ) = Σ_j δ_j b_j(x).
// An empty answer offers its nearest matches instead (nearer_match below).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "model/pose_model.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"

namespace posemap::maps {

using Labels = std::array<int, kPartCount>;  // 0 = L0 (any), 1..B

// The query defaults: one set for `posemap query`/`synth`, the API and the
// studio page (docs/maps-and-synthesis.md, docs/api.md).  p1: cells at
// least as high as the 1st percentile of the training points' heights, the
// confident region, where the background's extrapolated poses are left out.
inline constexpr int kDefaultLevels = 5;
inline constexpr int kDefaultGrid = 100;
inline constexpr std::string_view kDefaultBase = "mean";
inline constexpr std::string_view kDefaultThreshold = "p1";
inline constexpr std::string_view kDefaultNormalization = "balanced";

// One part's label: "L2", "l2" or "2"; "L0", "*" or "any" for any (0);
// blanks around it are ignored.  No value when the text is not a label (the
// range, 0..levels, is the caller's to check).
std::optional<int> parse_label(std::string_view text);
std::string format_label(int label);  // "L2"
// "L1,L1,L1,L2,L2" (also "{L1, L1, ...}", "1,1,1,2,2", "L0" or "*" for any);
// exactly five.  Throws Error naming the bad item.
Labels parse_labels(std::string_view text);
std::string format_labels(const Labels& labels);  // "L1,L1,L1,L2,L2"

struct Threshold {
  enum class Kind { None, Absolute, Percentile } kind = Kind::None;
  double value = 0.0;  // the height, or P in 0..100
};
// "-12.5" (absolute height) or "p25" / "P25" (25th percentile of the
// heights of the training points); throws Error.
Threshold parse_threshold(std::string_view text);
// The absolute height a threshold stands for (−∞ for None).
double resolve_threshold(const model::PoseModel& model, const Threshold& threshold);

struct Query {
  Labels labels{};
  int levels = 5;  // B_p; must equal the maps' levels (throws Error otherwise)
  Threshold threshold;
};

struct Candidate {
  int rank = 1;              // 1 = best
  int cell = 0;              // grid index iy·G + ix
  Eigen::Vector2d x{0, 0};   // latent coordinates of the cell
  double height = 0.0;       // h(x)
  double score = 0.0;        // I(φ) = Σ_j δ_j b_j(x)
  std::array<int, kPartCount> level{};
  std::array<double, kPartCount> b{};
  int region_cells = 0;      // size of the connected region it represents
  // The largest |level_j − label_j| over the labelled parts: 0 for an exact
  // candidate; for a nearest match, how far its worst part is off the ask
  // (above kNearStepLimit: some part is far off, worth a warning).
  int worst_steps = 0;
};

// How far levels are from the asked labels, over the labelled parts (L0
// parts count nothing): the total Σ_j |level_j − label_j| and the largest
// single |level_j − label_j|.
struct LevelSteps {
  int total = 0;
  int worst = 0;
};
LevelSteps level_steps(const std::array<int, kPartCount>& level, const Labels& asked);

// The nearest-match ranking, lexicographic:
//   1. the class: 0 when every labelled part is within kNearStepLimit (one)
//      level of its label, else 1 — so a match with one part far off (L4
//      where L1 was asked) never ranks above one whose every part is within
//      a level, whatever their totals;
//   2. the total level distance Σ_j |level_j − label_j|, least first;
//   3. the height h(x), highest first; 4. the score I(φ), highest first;
//   5. the cell index, lowest first (a total order).
// The nearest matches of an empty answer are the regions of the cells with
// the best (class, total), ranked by 3-5; nearest_distance is that total.
inline constexpr int kNearStepLimit = 1;
int near_class(const LevelSteps& steps);  // 0 or 1, as above
// True when p ranks strictly before q as a nearest match for the ask.
bool nearer_match(const Candidate& p, const Candidate& q, const Labels& asked);

// Why an answer is empty: for each labelled part, how many cells pass it
// alone and how many pass all other constraints, and the nearest levels (below
// and above its label) that would make the answer non-empty with the other
// constraints kept.
struct PartDiagnosis {
  int part = 0;
  int label = 0;
  int cells_alone = 0;    // cells with this level (threshold not applied)
  int cells_without = 0;  // cells passing every other label and the threshold
  std::optional<int> nearest_below, nearest_above;
};

struct QueryAnswer {
  Query query;
  double threshold_height = 0.0;  // resolved (−inf when none)
  std::vector<std::uint8_t> mask; // cells(): 1 inside the answer
  int cells = 0;                  // cells inside
  // Captured poses (reconstructed training frames) with the asked levels on
  // the maps' scale: 0 says the combination was never captured, so an exact
  // answer can only be a pose the model made up.
  int captured_matches = 0;
  // Those poses, highest h(x_i) first: the peaks of h are often narrower
  // than a grid cell, so a captured pose can have the asked levels where no
  // cell does.
  struct CapturedPose {
    int row = 0;          // training row
    std::string clip;     // its clip and training-frame index: base/key spec frame:CLIP:INDEX
    int index = 0;
    Eigen::Vector2d x{0, 0};
    double height = 0.0;  // h(x_i)
    std::array<int, kPartCount> level{};  // its levels on the maps' scale
  };
  std::vector<CapturedPose> captured;
  int confident_cells = 0;  // cells with h(x) ≥ the threshold, whatever their levels
  std::vector<Candidate> candidates;  // one per connected region (8-neighbour), ranked
  // When empty:
  std::vector<PartDiagnosis> diagnosis;
  std::string binding;                  // e.g. "left arm = L5" or "threshold"
  std::optional<double> max_threshold;  // highest threshold with a non-empty answer for the labels
  std::string message;                  // one human sentence summarising the above
  // Also when empty: the closest matches, cells passing the threshold whose
  // levels are nearest to the labels by nearer_match — the least
  // Σ_j |level_j − label_j| over the labelled parts among the cells whose
  // every part is within a level of its label when there are such cells,
  // else among all — one per connected region, ranked like candidates.
  // nearest_distance is that total (every nearest match's, so nearest[0]'s);
  // each match's worst_steps says how far its worst part is off.
  int nearest_distance = 0;
  std::vector<Candidate> nearest;

  bool empty() const { return cells == 0; }
};

// Runs a query on maps (grid, levels, b and h from compute_pose_maps).
QueryAnswer run_query(const model::PoseModel& model, const PoseMaps& maps, const Query& query);

nlohmann::json query_to_json(const QueryAnswer& answer, int max_candidates = 20);

}  // namespace posemap::maps
