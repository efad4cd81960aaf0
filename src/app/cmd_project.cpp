// posemap project MODEL INPUT.bvh: the inverse mapping (method.md §3) of every
// frame of a clip, with the reconstruction error f(x) − y of each; or of the
// rows of a matrix (--matrix) on a model trained on one.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "app/cli_options.h"
#include "app/cmd_train_inputs.h"
#include "app/commands.h"
#include "base/error.h"
#include "base/progress.h"
#include "model/pose_model.h"
#include "model/projection.h"
#include "gp/projection.h"
#include "motion/bvh.h"
#include "motion/dataset.h"

namespace posemap::app {
namespace {

struct ProjectArgs {
  std::string model;
  std::string input;
  std::string matrix;  // rows of a matrix model's features instead of a clip
  std::string frames;
  bool json = false;
  int threads = 0;
  int starts = 3;
  bool no_floor = false;
  bool no_guard = false;
};

// What is projected: feature rows and the frame (or row) number of each.
struct ProjectInput {
  std::string name;
  Eigen::MatrixXd Y;
  int first = 0, step = 1;
};

// A model trained with --matrix projects rows of a matrix (text or .npy)
// with as many columns as it has features; a motion model, a clip.
ProjectInput read_input(const ProjectArgs& args, const model::PoseModel& model) {
  if (args.matrix.empty() == args.input.empty())
    fail("give a BVH clip (for a motion model) or --matrix FILE (for a model trained with --matrix), not both or neither");
  if (args.matrix.empty()) {
    model.require_motion("project on a clip");
    motion::Clip clip = motion::read_bvh(args.input);
    // A clip of another performer is retargeted to the model's skeleton.
    motion::DatasetOptions options;
    options.reference = model.skeleton();
    options.reference_name = "the model's";
    if (!args.frames.empty()) options.selections.push_back(motion::parse_frame_range(args.frames));
    motion::Dataset data = motion::build_dataset({clip}, options);
    for (const std::string& n : data.notes) print_note("note: ", n);
    const motion::Segment& seg = data.segments.front();
    return {args.input, model.encoding().encode(data), seg.source_first_frame, seg.step};
  }
  if (model.has_motion())
    fail("--matrix {}: {} is a motion model; give a BVH clip (a matrix projects on a model trained with --matrix)",
         args.matrix, args.model);
  if (!args.frames.empty()) fail("--frames applies to a clip, not to --matrix");
  Eigen::MatrixXd Y = read_matrix(args.matrix, [](long long, long long) {});
  if (Y.cols() != model.gp().features())
    fail("--matrix {}: {} columns; the model has {} features", args.matrix, Y.cols(), model.gp().features());
  return {args.matrix, std::move(Y), 0, 1};
}

void run_project(const ProjectArgs& args) {
  model::PoseModel model = model::PoseModel::load(args.model);
  const ProjectInput in = read_input(args, model);
  const Eigen::MatrixXd& Y = in.Y;
  Progress progress("projecting", Y.rows(), !args.json);
  // Consecutive frames: each warm-starts from the previous one's point as
  // well as from the nearest training frames; runs of frames in parallel.
  gp::ProjectOptions po;
  po.sequential = args.matrix.empty();  // a matrix's rows need not be consecutive
  po.threads = args.threads;
  po.starts = args.starts;
  po.noise_floor = !args.no_floor;
  po.progress = [&](long done) { progress.update(done); };
  model::PoseProjection proj = model::project_poses(model, Y, po, !args.no_guard);
  const Eigen::MatrixXd& X = proj.latent;
  progress.finish();
  Eigen::MatrixXd F;
  Eigen::VectorXd var;
  model.predict(X, &F, &var);
  Eigen::VectorXd h = model.height(X);
  // Errors in feature units: RMS over the features, and scaled by the
  // model's w (the units the model weighs them in).
  Eigen::VectorXd w = model.gp().scales();
  const double D = static_cast<double>(Y.cols());
  nlohmann::json rows = nlohmann::json::array();
  std::string text = fmt::format("{}: {} {} projected into {} ({}-D latent space)\n", in.name, Y.rows(),
                                 args.matrix.empty() ? "frames" : "rows", args.model, model.latent_dim());
  text += fmt::format("{:>7} {:>24} {:>12} {:>12} {:>10}\n", "frame", "latent", "rms error", "scaled rms",
                      "height");
  double total = 0;
  for (Eigen::Index i = 0; i < Y.rows(); ++i) {
    Eigen::RowVectorXd r = F.row(i) - Y.row(i);
    double rms = std::sqrt(r.squaredNorm() / D);
    double scaled = std::sqrt(r.cwiseProduct(w.transpose()).squaredNorm() / D);
    total += rms;
    int frame = in.first + static_cast<int>(i) * in.step;
    // X is column-major: a row's coordinates are not contiguous.
    std::vector<double> x(static_cast<std::size_t>(X.cols()));
    for (Eigen::Index c = 0; c < X.cols(); ++c) x[static_cast<std::size_t>(c)] = X(i, c);
    rows.push_back({{"frame", frame}, {"latent", x}, {"rms_error", rms}, {"scaled_rms_error", scaled},
                    {"variance", var(i)}, {"height", h(i)}});
    std::string xs;
    for (double v : x) xs += fmt::format("{}{:.4f}", xs.empty() ? "" : ", ", v);
    text += fmt::format("{:>7} {:>24} {:>12.6g} {:>12.6g} {:>10.4g}\n", frame, xs, rms, scaled, h(i));
  }
  if (args.json) {
    nlohmann::json out = {{"model", args.model}, {"input", in.name}, {"frames", rows},
                          {"mean_rms_error", total / static_cast<double>(Y.rows())},
                          {"from_training", proj.from_training}, {"polished", proj.polished}};
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    text += fmt::format("mean rms error {:.6g} (feature units)", total / static_cast<double>(Y.rows()));
    // A matrix model has no joints to guard.
    if (model.has_motion())
      text += fmt::format("; joint guard: {} of {} frames at a training frame's point (nearer in joint positions "
                          "than x*), {} polished", proj.from_training, Y.rows(), proj.polished);
    text += "\n";
    print_text(stdout, text);
  }
}

}  // namespace

void add_project_command(CLI::App& app) {
  auto args = std::make_shared<ProjectArgs>();
  auto* cmd = app.add_subcommand("project", "Map every frame of a clip to its latent point (inverse mapping)");
  cmd->add_option("model", args->model, "Model file (from posemap train)")->required();
  cmd->add_option("input", args->input, "BVH clip on the model's skeleton");
  cmd->add_option("--matrix", args->matrix,
                  "Rows of a matrix (text or .npy, as train --matrix reads) to project on a model trained with "
                  "--matrix; each row's number is its frame");
  cmd->add_option("--frames", args->frames, "Frame range A:B, 0-based, B excluded, negative from the end (after a T-pose frame is dropped)");
  cmd->add_option("--threads", args->threads, fmt::format("Worker threads (0: one per core; at most {})", kMaxThreads))
      ->capture_default_str()
      ->check(CLI::Range(0, kMaxThreads));
  cmd->add_option("--starts", args->starts, "Nearest training frames each frame starts from")->capture_default_str();
  cmd->add_flag("--no-noise-floor", args->no_floor,
                "The plain inverse mapping of method.md §3 (no noise floor; docs/inverse-mapping.md)");
  cmd->add_flag("--no-joint-guard", args->no_guard,
                "Keep x*(y) even where a training frame's point is nearer in joint positions "
                "(docs/inverse-mapping.md, eq. I4)");
  add_json_flag(cmd, args->json, "");
  cmd->callback([args] { run_project(*args); });
}

}  // namespace posemap::app
