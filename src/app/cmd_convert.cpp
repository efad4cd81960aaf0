#include <fmt/format.h>

#include "app/commands.h"
#include "base/error.h"

namespace posemap::app {

void add_convert_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("convert", "(not built yet)");
  cmd->callback([] { fail("'convert' is not built yet"); });
}

}  // namespace posemap::app
