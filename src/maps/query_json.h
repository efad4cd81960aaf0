// A query answer as `posemap query --json` prints it and POST /api/query
// returns it: one schema for both (docs/api.md, "Query answers").
#pragma once

#include <nlohmann/json.hpp>

#include "maps/pose_maps.h"
#include "maps/query.h"

namespace posemap::maps {

// query_to_json (the labels, threshold, cells, candidates, captured poses
// and, for an empty answer, its diagnosis and nearest matches, each nearest
// match with "worst_steps", its largest per-part level distance), plus the maps
// it ran on: "grid", "box", "layout", "normalization", "keep_heading",
// "base" {"spec", "description"}, and "mask", the answer's cells as a string
// of '0'/'1' in grid index order.
nlohmann::json query_answer_json(const QueryAnswer& answer, const PoseMaps& maps, int max_candidates = 20);

}  // namespace posemap::maps
