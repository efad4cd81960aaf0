// posemap latent MODEL -o latent.png [--grid G] [--size PX] [--values FILE.json]:
// the latent picture (Fig. 1): h(x) as a heat map, training points by clip.
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <string>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "maps/latent_picture.h"
#include "maps/pictures.h"

namespace posemap::app {
namespace {

struct LatentArgs {
  std::string model;
  std::string output;
  std::string values;
  int grid = 100;
  int size = 640;
  double margin = 0.0;
};

void run_latent(const LatentArgs& a) {
  if (is_stdout_path(a.output) && is_stdout_path(a.values))
    fail("-o - and --values -: only one output can go to standard output");
  // The summary goes to stderr when an output goes to stdout (-o -, --values -).
  FILE* summary = is_stdout_path(a.output) || is_stdout_path(a.values) ? stderr : stdout;
  model::PoseModel model = model::PoseModel::load(a.model);
  if (a.margin < 0 || a.margin > 1) fail("--margin {}: expected a fraction between 0 and 1", a.margin);
  maps::LatentField field = maps::compute_latent_field(model, a.grid, a.margin);
  maps::LatentPictureOptions o;
  o.size = a.size;
  maps::render_latent_picture(model, field, o).write_png(a.output);
  print_text(summary, fmt::format("wrote {}: h(x) on a {}x{} grid over x1 [{:.4g}, {:.4g}], x2 [{:.4g}, {:.4g}]; "
                         "h from {:.5g} to {:.5g}; {} training points in {} clip(s)\n",
                         a.output, a.grid, a.grid, field.grid.box.x0, field.grid.box.x1, field.grid.box.y0,
                         field.grid.box.y1, field.min, field.max, model.latent().rows(), model.segments().size()));
  if (!a.values.empty()) {
    write_file_atomic(a.values, maps::latent_field_to_json(model, field).dump() + "\n");
    print_text(summary, fmt::format("wrote {}: the raw grid of h(x)\n", a.values));
  }
}

}  // namespace

void add_latent_command(CLI::App& app) {
  auto args = std::make_shared<LatentArgs>();
  auto* cmd = app.add_subcommand("latent", "Draw the latent picture: the height h(x) with the training points by clip");
  cmd->add_option("model", args->model, "Model file")->required();
  cmd->add_option("-o,--output", args->output, "PNG to write")->required();
  cmd->add_option("--grid", args->grid, "Grid points per axis")->capture_default_str();
  cmd->add_option("--size", args->size, "Side of the plot area in pixels")->capture_default_str();
  cmd->add_option("--margin", args->margin, "Widen the training points' box by this fraction on each side")
      ->capture_default_str();
  cmd->add_option("--values", args->values, "Also write the raw grid of h(x) as JSON");
  cmd->callback([args] { run_latent(*args); });
}

}  // namespace posemap::app
