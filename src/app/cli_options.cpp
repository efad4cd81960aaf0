#include "app/cli_options.h"

namespace posemap::app {

void add_json_flag(CLI::App* cmd, bool& json, const std::string& what) {
  cmd->add_flag("--json", json, what.empty() ? std::string("Print JSON") : "Print " + what + " as JSON");
}

void add_floor_option(CLI::App* cmd, std::optional<double>& floor, const std::string& fallback) {
  cmd->add_option("--floor", floor, "Floor height along the up axis (file units); default: " + fallback);
}

}  // namespace posemap::app
