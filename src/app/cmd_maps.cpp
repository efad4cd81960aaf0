// posemap maps MODEL --base SPEC -o DIR: the five pose maps (method.md §4),
// the latent picture, an overview sheet and maps.json.
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "app/cli_options.h"
#include "app/commands.h"
#include "app/map_args.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "maps/latent_picture.h"
#include "maps/parts.h"
#include "maps/pictures.h"
#include "maps/pose_maps.h"

namespace posemap::app {
namespace {

struct MapsArgs {
  std::string model;
  std::string output;
  int size = 400;
  MapArgs map;
};

void run_maps(const MapsArgs& a) {
  auto t0 = std::chrono::steady_clock::now();
  // The whole set goes into a temporary folder swapped in at the end
  // (base/atomic_file.h): a failing or interrupted run leaves -o as it was.
  OutputFolder folder(a.output);
  model::PoseModel model = model::PoseModel::load(a.model);
  model.require_motion("pose maps");
  const maps::MapSpec spec = a.map.spec(model);  // reads --parts
  // Never over an input: a model or --parts file named maps.json
  // in -o, known by its inode, whatever path named it.
  std::vector<std::string> names;
  for (int p = 0; p < maps::kPartCount; ++p) names.push_back(fmt::format("map_{}.png", maps::part_key(p)));
  for (const char* n : {"latent.png", "overview.png", "maps.json"}) names.emplace_back(n);
  folder.check_names(names);
  const maps::PoseMaps m = maps::compute_maps(model, spec);
  const maps::Parts& parts = m.parts;
  const maps::BasePose& base = m.base;
  maps::LatentField field = maps::latent_field_from(m.grid, m.height);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::string out = fmt::format("pose maps of {} against {} ({}x{} grid, {} levels, heading {}; {:.2f} s)\n",
                                a.model, base.description, a.map.grid, a.map.grid, a.map.levels,
                                a.map.keep_heading ? "kept" : "removed", seconds);
  maps::MapPictureOptions mo;
  mo.size = a.size;
  for (int p = 0; p < maps::kPartCount; ++p) {
    const std::string name = fmt::format("map_{}.png", maps::part_key(p));
    const std::filesystem::path f = folder.final_path(name);
    maps::render_pose_map(model, m, p, mo).write_png(folder.file(name));
    const auto& d = m.d[static_cast<size_t>(p)];
    out += fmt::format("wrote {}: {} ({} joints), d from {:.4g} to {:.4g}\n", f.string(), maps::part_title(p),
                       parts.joints[static_cast<size_t>(p)].size(), *std::min_element(d.begin(), d.end()),
                       *std::max_element(d.begin(), d.end()));
  }
  maps::LatentPictureOptions lo;
  lo.size = std::max(a.size, 480);
  std::filesystem::path latent = folder.final_path("latent.png");
  maps::render_latent_picture(model, field, lo).write_png(folder.file("latent.png"));
  out += fmt::format("wrote {}: the latent picture, h from {:.5g} to {:.5g}\n", latent.string(), field.min, field.max);
  maps::OverviewOptions oo;
  oo.panel = std::clamp(a.size * 9 / 10, 200, 600);
  std::filesystem::path overview = folder.final_path("overview.png");
  maps::render_overview(model, m, field, oo).write_png(folder.file("overview.png"));
  out += fmt::format("wrote {}: latent picture and the five maps side by side\n", overview.string());
  std::filesystem::path json = folder.final_path("maps.json");
  write_file_atomic(folder.file("maps.json"), maps::maps_to_json(m, model.skeleton()).dump() + "\n");
  out += fmt::format("wrote {}: raw d_j, b_j and levels per cell, h(x), the latent box\n", json.string());
  folder.commit();
  print_text(stdout, out);
}

}  // namespace

void add_maps_command(CLI::App& app) {
  auto args = std::make_shared<MapsArgs>();
  auto* cmd = app.add_subcommand("maps", "Draw the five pose maps against a base pose, the latent picture and an overview");
  cmd->add_option("model", args->model, "Model file")->required();
  cmd->add_option("-o,--output", args->output,
                  "Folder to write the PNGs and maps.json into (swapped in as one set; other files in it stay, "
                  "sub-folders are refused)")
      ->required();
  args->map.add_options(cmd, "", true);
  cmd->add_option("--size", args->size, "Side of each map's plot area in pixels")->capture_default_str();
  cmd->callback([args] { run_maps(*args); });
}

}  // namespace posemap::app
