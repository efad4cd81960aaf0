#include <fmt/format.h>

#include "app/commands.h"
#include "base/error.h"

namespace posemap::app {

void add_samples_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("samples", "(not built yet)");
  cmd->callback([] { fail("'samples' is not built yet"); });
}

}  // namespace posemap::app
