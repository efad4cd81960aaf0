#include <fmt/format.h>

#include "app/commands.h"
#include "base/error.h"

namespace posemap::app {

void add_demo_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("demo", "(not built yet)");
  cmd->callback([] { fail("'demo' is not built yet"); });
}

}  // namespace posemap::app
