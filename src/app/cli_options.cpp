#include "app/cli_options.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "base/terminal.h"

namespace posemap::app {

void add_json_flag(CLI::App* cmd, bool& json, const std::string& what) {
  cmd->add_flag("--json", json, what.empty() ? std::string("Print JSON") : "Print " + what + " as JSON");
}

void add_floor_option(CLI::App* cmd, std::optional<double>& floor, const std::string& fallback) {
  cmd->add_option("--floor", floor, "Floor height along the up axis (file units); default: " + fallback)
      ->check(finite_number());
}

const CLI::Validator& finite_number() {
  static const CLI::Validator v(
      [](std::string& s) -> std::string {
        char* end = nullptr;
        const double d = std::strtod(s.c_str(), &end);
        if (end == s.c_str() || *end != '\0') return "'" + s + "' is not a number";
        if (!std::isfinite(d)) return "'" + s + "' is not a finite number";
        return {};
      },
      "FINITE");
  return v;
}

void print_note(std::string_view lead, std::string_view text) {
  const std::string line = "posemap: " + std::string(lead) + printable(text) + "\n";
  std::fwrite(line.data(), 1, line.size(), stderr);
}

void print_text(std::FILE* to, std::string_view text) {
  const std::string safe = printable_text(text);
  std::fwrite(safe.data(), 1, safe.size(), to);
}

}  // namespace posemap::app
