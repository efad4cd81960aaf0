#include "maps/query_json.h"

#include <string>

namespace posemap::maps {

nlohmann::json query_answer_json(const QueryAnswer& answer, const PoseMaps& maps, int max_candidates) {
  nlohmann::json j = query_to_json(answer, max_candidates);
  put_grid_json(j, maps.grid);
  j["normalization"] = std::string(normalization_name(maps.normalization));
  j["keep_heading"] = maps.keep_heading;
  j["base"] = {{"spec", maps.base.spec}, {"description", maps.base.description}};
  std::string mask(answer.mask.size(), '0');
  for (std::size_t i = 0; i < answer.mask.size(); ++i)
    if (answer.mask[i]) mask[i] = '1';
  j["mask"] = mask;
  return j;
}

}  // namespace posemap::maps
