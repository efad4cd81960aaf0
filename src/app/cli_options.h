// Options several commands register (beside MapArgs, map_args.h): one
// definition each, so their names and help read the same everywhere.
#pragma once

#include <CLI/CLI.hpp>

#include <optional>
#include <string>

namespace posemap::app {

// --json: "Print WHAT as JSON" ("Print JSON" for an empty `what`).
void add_json_flag(CLI::App* cmd, bool& json, const std::string& what);
// --floor H: the floor height along the up axis in file units; `fallback`
// says what is used without it.
void add_floor_option(CLI::App* cmd, std::optional<double>& floor, const std::string& fallback);

}  // namespace posemap::app
