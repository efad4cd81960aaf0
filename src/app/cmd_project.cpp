// posemap project MODEL INPUT.bvh: the inverse mapping (method.md §3) of every
// frame of a clip, with the reconstruction error f(x) − y of each.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "app/commands.h"
#include "base/error.h"
#include "base/progress.h"
#include "gp/pose_model.h"
#include "motion/bvh.h"
#include "motion/dataset.h"

namespace posemap::app {
namespace {

struct ProjectArgs {
  std::string model;
  std::string input;
  std::string frames;
  bool json = false;
};

int parse_frame(std::string_view s, const std::string& spec) {
  int v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || v < 0)
    fail("--frames '{}': '{}' is not a non-negative whole number", spec, s);
  return v;
}

// The clip must be on the model's skeleton (same joints and channels).
void check_skeleton(const motion::Skeleton& model, const motion::Clip& clip) {
  const auto& a = model.joints;
  const auto& b = clip.skeleton.joints;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    if (a[i].name != b[i].name)
      fail("{}: joint {} is '{}' but the model's is '{}'", clip.source_path, i, b[i].name, a[i].name);
    if (a[i].channels != b[i].channels || a[i].parent != b[i].parent)
      fail("{}: joint '{}' differs from the model's (parent or channels)", clip.source_path, b[i].name);
  }
  if (a.size() != b.size())
    fail("{}: {} joints but the model's skeleton has {}", clip.source_path, b.size(), a.size());
}

void run_project(const ProjectArgs& args) {
  gp::PoseModel model = gp::PoseModel::load(args.model);
  model.require_motion("project");
  motion::Clip clip = motion::read_bvh(args.input);
  check_skeleton(model.skeleton(), clip);
  motion::DatasetOptions options;
  if (!args.frames.empty()) {
    auto colon = args.frames.find(':');
    if (colon == std::string::npos) fail("--frames '{}': expected A:B (first frame, end frame excluded)", args.frames);
    motion::ClipSelection sel;
    std::string_view all(args.frames);
    if (colon > 0) sel.begin = parse_frame(all.substr(0, colon), args.frames);
    if (colon + 1 < all.size()) sel.end = parse_frame(all.substr(colon + 1), args.frames);
    options.selections.push_back(sel);
  }
  motion::Dataset data = motion::build_dataset({clip}, options);
  Eigen::MatrixXd Y = model.encoding().encode(data);
  Progress progress("projecting", Y.rows(), !args.json);
  Eigen::MatrixXd X(Y.rows(), model.latent_dim());
  for (Eigen::Index i = 0; i < Y.rows(); ++i) {
    X.row(i) = model.project(Y.row(i));
    progress.update(static_cast<long>(i + 1));
  }
  progress.finish();
  Eigen::MatrixXd F;
  Eigen::VectorXd var;
  model.predict(X, &F, &var);
  Eigen::VectorXd h = model.height(X);
  // Errors in feature units: RMS over the features, and scaled by the
  // model's w (the units the model weighs them in).
  Eigen::VectorXd w = model.gp().scales();
  const double D = static_cast<double>(Y.cols());
  const motion::Segment& seg = data.segments.front();
  nlohmann::json rows = nlohmann::json::array();
  std::string text = fmt::format("{}: {} frames projected into {} ({}-D latent space)\n", args.input, Y.rows(),
                                 args.model, model.latent_dim());
  text += fmt::format("{:>7} {:>24} {:>12} {:>12} {:>10}\n", "frame", "latent", "rms error", "scaled rms",
                      "height");
  double total = 0;
  for (Eigen::Index i = 0; i < Y.rows(); ++i) {
    Eigen::RowVectorXd r = F.row(i) - Y.row(i);
    double rms = std::sqrt(r.squaredNorm() / D);
    double scaled = std::sqrt(r.cwiseProduct(w.transpose()).squaredNorm() / D);
    total += rms;
    int frame = seg.source_first_frame + static_cast<int>(i) * seg.step;
    std::vector<double> x(X.row(i).data(), X.row(i).data() + X.cols());
    rows.push_back({{"frame", frame}, {"latent", x}, {"rms_error", rms}, {"scaled_rms_error", scaled},
                    {"variance", var(i)}, {"height", h(i)}});
    std::string xs;
    for (double v : x) xs += fmt::format("{}{:.4f}", xs.empty() ? "" : ", ", v);
    text += fmt::format("{:>7} {:>24} {:>12.6g} {:>12.6g} {:>10.4g}\n", frame, xs, rms, scaled, h(i));
  }
  if (args.json) {
    nlohmann::json out = {{"model", args.model}, {"input", args.input}, {"frames", rows},
                          {"mean_rms_error", total / static_cast<double>(Y.rows())}};
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    text += fmt::format("mean rms error {:.6g} (feature units)\n", total / static_cast<double>(Y.rows()));
    std::printf("%s", text.c_str());
  }
}

}  // namespace

void add_project_command(CLI::App& app) {
  auto args = std::make_shared<ProjectArgs>();
  auto* cmd = app.add_subcommand("project", "Map every frame of a clip to its latent point (inverse mapping)");
  cmd->add_option("model", args->model, "Model file (from posemap train)")->required();
  cmd->add_option("input", args->input, "BVH clip on the model's skeleton")->required();
  cmd->add_option("--frames", args->frames, "Frame range A:B, 0-based, B excluded (after a T-pose frame is dropped)");
  cmd->add_flag("--json", args->json, "Print JSON");
  cmd->callback([args] { run_project(*args); });
}

}  // namespace posemap::app
