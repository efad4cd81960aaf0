#include <fmt/format.h>

#include "app/commands.h"
#include "base/error.h"

namespace posemap::app {

void add_fk_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("fk", "(not built yet)");
  cmd->callback([] { fail("'fk' is not built yet"); });
}

}  // namespace posemap::app
