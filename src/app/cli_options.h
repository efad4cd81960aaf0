// Options several commands register (beside MapArgs, map_args.h): one
// definition each, so their names and help read the same everywhere.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

namespace posemap::app {

// --json: "Print WHAT as JSON" ("Print JSON" for an empty `what`).
void add_json_flag(CLI::App* cmd, bool& json, const std::string& what);
// --floor H: the floor height along the up axis in file units; `fallback`
// says what is used without it.
void add_floor_option(CLI::App* cmd, std::optional<double>& floor, const std::string& fallback);

// A validator refusing what is not a finite number (nan, inf, 1e999) at parse
// time: CLI::Range alone lets NaN through (every comparison with it is false).
const CLI::Validator& finite_number();
// The most threads a --threads option takes (far above any machine posemap
// runs on; 100,000 would only make the thread pool fail).
inline constexpr int kMaxThreads = 256;

// "posemap: LEAD TEXT" on stderr, TEXT escaped for the terminal
// (base/terminal.h): warnings and notes carry clip names and paths.
void print_note(std::string_view lead, std::string_view text);
// A command's summary (paths, clip and joint names in it) as terminal-safe
// text: control bytes escaped, line breaks kept.
void print_text(std::FILE* to, std::string_view text);

}  // namespace posemap::app
