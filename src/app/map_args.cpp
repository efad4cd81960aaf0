#include "app/map_args.h"

#include <cctype>
#include <cstdio>

#include "app/cli_options.h"
#include "base/error.h"

namespace posemap::app {

namespace {
// "Query keys: base pose ..." or, without a prefix, "Base pose ...".
std::string help(const std::string& prefix, std::string text) {
  if (prefix.empty() && !text.empty()) text[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(text[0])));
  return prefix + text;
}
}  // namespace

void MapArgs::add_options(CLI::App* cmd, const std::string& prefix, bool base_required) {
  auto* b = cmd->add_option("--base", base, help(prefix, "base pose: frame:CLIP:INDEX, rest, mean or pose:FILE.bvh:FRAME"));
  if (base_required)
    b->required();
  else
    b->capture_default_str();
  cmd->add_option("--grid", grid, help(prefix, "grid points per axis (paper: 100)"))->capture_default_str();
  cmd->add_option("--levels", levels, help(prefix, "number of levels B (paper: 5)"))->capture_default_str();
  cmd->add_option("--parts", parts, help(prefix, "body-part override (JSON, see posemap parts --json)"));
  cmd->add_flag("--keep-heading", keep_heading, help(prefix, "compare poses with the root's heading kept (the paper's behaviour)"));
  cmd->add_option("--normalize", normalize,
                  help(prefix, "level scale: bands at quantiles of the captured poses' distances (balanced), or eq. (10) "
                               "min/max over every grid cell (grid, the paper), over confident cells only "
                               "(confident) or over the training poses (data)"))
      ->capture_default_str();
}

maps::MapSpec MapArgs::spec(const model::PoseModel& model) const {
  maps::MapSpec s;
  s.base = base;
  s.grid = grid;
  s.levels = levels;
  s.keep_heading = keep_heading;
  s.normalization = maps::parse_normalization(normalize);  // option errors before any work
  maps::check_grid_fits(model, grid);
  s.parts = maps::model_parts(model, parts);
  for (const auto& w : s.parts->warnings) print_note("warning: ", w);
  return s;
}

}  // namespace posemap::app
