#include <fmt/format.h>

#include "app/commands.h"
#include "base/error.h"

namespace posemap::app {

void add_inspect_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("inspect", "(not built yet)");
  cmd->callback([] { fail("'inspect' is not built yet"); });
}

}  // namespace posemap::app
