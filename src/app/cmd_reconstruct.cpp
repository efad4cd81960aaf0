// posemap reconstruct MODEL --at X,Y -o pose.bvh: the pose f(x) at a latent
// point (method.md §3, eqs. 6-8) as a one-frame clip.
#include <fmt/format.h>

#include <charconv>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app/cli_options.h"
#include "app/commands.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "model/pose_model.h"
#include "motion/bvh.h"

namespace posemap::app {
namespace {

struct ReconstructArgs {
  std::string model;
  std::string at;
  std::string output;
};

void run_reconstruct(const ReconstructArgs& args) {
  model::PoseModel model = model::PoseModel::load(args.model);
  model.require_motion("reconstruct");
  std::vector<double> coords;
  std::string_view rest(args.at);
  while (true) {
    auto comma = rest.find(',');
    std::string_view tok = rest.substr(0, comma);
    while (!tok.empty() && tok.front() == ' ') tok.remove_prefix(1);
    while (!tok.empty() && tok.back() == ' ') tok.remove_suffix(1);
    double v = 0;
    auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (tok.empty() || ec != std::errc() || p != tok.data() + tok.size() || !std::isfinite(v))
      fail("--at '{}': '{}' is not a number", args.at, tok);
    coords.push_back(v);
    if (comma == std::string_view::npos) break;
    rest = rest.substr(comma + 1);
  }
  if (static_cast<int>(coords.size()) != model.latent_dim())
    fail("--at '{}': {} coordinates, but the model's latent space has {}", args.at, coords.size(),
         model.latent_dim());
  Eigen::MatrixXd x = Eigen::Map<Eigen::RowVectorXd>(coords.data(), static_cast<Eigen::Index>(coords.size()));
  motion::Clip clip;
  clip.name = "reconstruction";
  clip.skeleton = model.skeleton();
  clip.frame_time = model.frame_time();
  clip.frames = model.pose_channels(x);
  motion::write_bvh(args.output, clip);
  Eigen::VectorXd var;
  model.predict(x, nullptr, &var);
  // The summary goes to stderr when the BVH went to stdout (-o -).
  print_text(is_stdout_path(args.output) ? stderr : stdout, fmt::format("wrote {}: the pose at ({}), variance σ² {:.6g}, height h {:.6g}\n", args.output,
                         fmt::join(coords, ", "), var(0), model.height(x)(0)));
}

}  // namespace

void add_reconstruct_command(CLI::App& app) {
  auto args = std::make_shared<ReconstructArgs>();
  auto* cmd = app.add_subcommand("reconstruct", "Write the pose at a latent point as a one-frame BVH clip");
  cmd->add_option("model", args->model, "Model file (from posemap train)")->required();
  cmd->add_option("--at", args->at, "Latent point, comma-separated (e.g. 0.5,-1.2)")->required();
  cmd->add_option("-o,--output", args->output, "BVH file to write")->required();
  cmd->callback([args] { run_reconstruct(*args); });
}

}  // namespace posemap::app
