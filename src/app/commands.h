// Each subcommand lives in its own cmd_<name>.cpp and registers itself on the
// CLI11 app here.  A command's callback throws posemap::Error for bad input;
// main() prints it and exits 1.
#pragma once

#include <CLI/CLI.hpp>

namespace posemap::app {

void add_inspect_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_fk_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_samples_command(CLI::App& app);
void add_serve_command(CLI::App& app);
void add_train_command(CLI::App& app);
void add_project_command(CLI::App& app);
void add_reconstruct_command(CLI::App& app);
void add_parts_command(CLI::App& app);
void add_latent_command(CLI::App& app);
void add_maps_command(CLI::App& app);
void add_query_command(CLI::App& app);
void add_synth_command(CLI::App& app);
void add_metrics_command(CLI::App& app);
void add_render_command(CLI::App& app);
void add_pack_commands(CLI::App& app);  // pack and unpack
void add_export_command(CLI::App& app);

}  // namespace posemap::app
