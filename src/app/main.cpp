// posemap: motion-capture clips in, pose maps and new motions out.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <new>
#include <string_view>

#include "app/commands.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "base/interrupt.h"
#include "base/terminal.h"

namespace {
// One line on stderr with the message escaped (base/terminal.h): a clip or
// path name with ESC, BEL, CR or LF must not act on the terminal, and a NUL
// must not cut the message short (fwrite of the whole escaped text).
void print_message(std::string_view lead, std::string_view message) {
  const std::string line = std::string(lead) + posemap::printable(message) + "\n";
  std::fwrite(line.data(), 1, line.size(), stderr);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "posemap: embeds motion-capture clips in a 2-D latent space (Scaled GPLVM), draws pose maps,\n"
      "finds target poses and synthesises new BVH motions."};
  app.set_version_flag("--version", std::string("posemap ") + POSEMAP_VERSION);
  app.require_subcommand(1);
  posemap::app::add_inspect_command(app);
  posemap::app::add_convert_command(app);
  posemap::app::add_fk_command(app);
  posemap::app::add_samples_command(app);
  posemap::app::add_demo_command(app);
  posemap::app::add_serve_command(app);
  posemap::app::add_train_command(app);
  posemap::app::add_project_command(app);
  posemap::app::add_reconstruct_command(app);
  posemap::app::add_parts_command(app);
  posemap::app::add_latent_command(app);
  posemap::app::add_maps_command(app);
  posemap::app::add_query_command(app);
  posemap::app::add_synth_command(app);
  posemap::app::add_metrics_command(app);
  posemap::app::add_render_command(app);
  posemap::app::add_pack_commands(app);
  posemap::app::add_export_command(app);
  // Ctrl-C / SIGTERM / SIGHUP remove temporary outputs; -o may not name an input.
  posemap::install_interrupt_handler();
  posemap::set_input_tracking(true);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const posemap::EndBySignal& e) {
    // A job stopped by a signal wrote what it had; it still ends as stopped
    // (130 / 143 / 129 in a shell), so `posemap train && next` goes no further.
    posemap::end_by_signal(e.signal);
  } catch (const posemap::Error& e) {
    print_message("posemap: error: ", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    // Estimates refuse what will not fit before it is allocated; one that
    // missed (another process took the memory meanwhile, a limit unseen)
    // still ends with a message a user can act on, not "internal error".
    print_message("posemap: error: ",
                  "out of memory: this command needed more memory than the system, its RLIMIT_AS (ulimit -v) or "
                  "its cgroup allows; free memory or raise the limit, or make the work smaller (fewer frames "
                  "with --every, the sparse model, a smaller --grid)");
    return 1;
  } catch (const std::exception& e) {
    print_message("posemap: internal error: ", e.what());
    return 2;
  }
  return 0;
}
