// posemap.train: the library's training entries (model::train_pose_model
// for clips, gp::train_latent_gp for a matrix), as `posemap train` calls
// them, with the GIL released while the optimiser runs.  After every
// iteration the GIL is taken back for a moment: Python's pending signals
// are run (Ctrl-C) and the callback is called.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/error.h"
#include "bindings.h"
#include "gp/sgplvm.h"
#include "gp/train.h"
#include "gp/train_estimate.h"
#include "model/pose_model.h"
#include "model/train_plan.h"
#include "motion/dataset.h"
#include "motion/encoding.h"

namespace posemap::python {
namespace {

struct TrainArgs {
  std::string model = "auto";
  int inducing = gp::kDefaultInducing;
  std::string encoding = motion::encoding_name(model::kDefaultEncoding);
  bool back_constraints = model::kDefaultBackConstraints;
  std::string dynamics = "none";
  bool balanced = false;
  int iterations = model::kDefaultIterations;
  int latent_dim = model::kDefaultLatentDim;
  bool plain = false;
  std::string optimizer = "auto";
  std::string scales = "joint";
  int every = 1;
  int threads = 0;
};

// What the iterations hand back to Python: the callback, and the first
// exception it (or a signal handler) raised.
struct Progress {
  py::object callback;
  std::optional<py::error_already_set> error;

  bool step(const gp::IterationInfo& info) {
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (callback.is_none()) return true;
      py::object r = callback(info.iteration, info.objective);
      return r.is_none() || PyObject_IsTrue(r.ptr()) != 0;
    } catch (py::error_already_set& e) {
      error.emplace(std::move(e));
      return false;
    }
  }
};

std::vector<motion::Clip> clips_of(const py::handle& data) {
  std::vector<motion::Clip> clips;
  if (py::isinstance<motion::Clip>(data)) {
    clips.push_back(data.cast<const motion::Clip&>());
    return clips;
  }
  for (const py::handle& c : data) clips.push_back(c.cast<const motion::Clip&>());
  if (clips.empty()) fail("train: nothing to train on (an empty list of clips)");
  return clips;
}

bool is_clips(const py::handle& data) {
  if (py::isinstance<motion::Clip>(data)) return true;
  if (!py::isinstance<py::list>(data) && !py::isinstance<py::tuple>(data)) return false;
  for (const py::handle& c : data)
    if (!py::isinstance<motion::Clip>(c)) return false;
  return true;
}

gp::SgplvmOptions model_options(const TrainArgs& a) {
  if (a.latent_dim < 1) fail("latent_dim={}: expected at least 1", a.latent_dim);
  if (a.iterations < 0) fail("iterations={}: expected at least 0", a.iterations);
  if (a.every < 1) fail("every={}: expected a whole number of at least 1", a.every);
  if (a.inducing < 1) fail("inducing={}: expected at least 1", a.inducing);
  if (a.scales != "joint" && a.scales != "profile") fail("scales='{}': expected joint or profile", a.scales);
  gp::SgplvmOptions o;
  o.dynamics = gp::parse_dynamics(a.dynamics);
  if (a.balanced && o.dynamics.order == 0) fail("balanced=True weighs the dynamics term: give dynamics='1' or '2'");
  o.dynamics.balanced = a.balanced;
  o.latent_dim = a.latent_dim;
  o.plain = a.plain;
  o.scales = a.scales == "joint" ? gp::ScaleMode::Joint : gp::ScaleMode::Profile;
  o.warn = [](const std::string& w) {
    py::gil_scoped_acquire gil;
    warn(w);
  };
  return o;
}

// The GP's kind for this size, and a refusal before anything large is
// allocated when training would not fit in memory (as the CLI).
void plan(const TrainArgs& a, const gp::SgplvmOptions& o, long long rows, int features, gp::ModelChoice& choice) {
  model::TrainRequest req;
  req.rows = rows;
  req.features = features;
  req.latent_dim = a.latent_dim;
  req.iterations = a.iterations;
  req.threads = a.threads;
  req.choice = choice;
  req.dynamics = o.dynamics.order > 0;
  req.back_constraints = a.back_constraints;
  const model::TrainPlan p = model::plan_training(req, gp::available_memory_bytes());
  if (p.refusal == model::Refusal::SparseDynamics)
    fail("dynamics needs the dense model (the sparse model has no dynamics term): give model='dense' or 'auto'");
  choice = p.choice;
}

nlohmann::json training_info(const TrainArgs& a, const model::PoseModel& m, const gp::TrainReport& r) {
  const gp::LatentGp& g = m.gp();
  return {{"optimizer", gp::optimizer_name(r.optimizer)},
          {"model", gp::model_kind_name(g.kind())},
          {"mode", a.plain ? "plain" : "scaled"},
          {"back_constraints", a.back_constraints},
          {"dynamics", g.dynamics() ? g.dynamics()->name() : "none"},
          {"iterations", r.iterations},
          {"evaluations", r.evaluations},
          {"seconds", r.seconds},
          {"stop_reason", gp::stop_reason_name(r.reason)},
          {"initial_objective", r.initial_objective},
          {"objective", r.objective},
          {"E", r.peer_objective},
          {"from", "python"}};
}

std::shared_ptr<model::PoseModel> train(const py::handle& data, const TrainArgs& a, const py::object& callback) {
  gp::SgplvmOptions options = model_options(a);
  gp::TrainOptions train;
  train.optimizer = gp::parse_optimizer_name(a.optimizer);
  train.threads = a.threads;
  train.back_constraints = a.back_constraints;
  train.optimizer_options.max_iterations = a.iterations;
  gp::ModelChoice choice;
  choice.kind = gp::parse_model_kind(a.model);
  choice.inducing = a.inducing;
  Progress progress{callback, std::nullopt};
  train.optimizer_options.callback = [&progress](const gp::IterationInfo& info) { return progress.step(info); };

  std::optional<model::PoseModel> model;
  gp::TrainReport report;
  if (is_clips(data)) {
    const motion::EncodingKind enc = motion::parse_encoding_name(a.encoding);
    motion::DatasetOptions dopt;
    dopt.every = a.every;
    const motion::Dataset d = motion::build_dataset(clips_of(data), dopt);
    for (const std::string& n : d.notes) warn(n);
    plan(a, options, d.rows(), d.skeleton.channel_count, choice);
    py::gil_scoped_release release;
    model::TrainedPoseModel t = model::train_pose_model(d, enc, options, train, choice);
    model.emplace(std::move(t.model));
    report = t.report;
  } else {
    if (a.every != 1) fail("every={} applies to clips, not to a matrix (take Y[::K] yourself)", a.every);
    const Eigen::MatrixXd Y = to_matrix(data, "train: the data (clips, or a matrix of rows x features)");
    plan(a, options, Y.rows(), static_cast<int>(Y.cols()), choice);
    motion::Segment seg;
    seg.name = "matrix";
    seg.rows = static_cast<int>(Y.rows());
    py::gil_scoped_release release;
    gp::TrainedGp g = gp::train_latent_gp(Y, options, train, choice);
    model.emplace(model::PoseModel::matrix_model({seg}, std::move(g.gp)));
    report = g.report;
  }
  model->set_training_info(training_info(a, *model, report));
  auto out = std::make_shared<model::PoseModel>(std::move(*model));
  if (progress.error) {
    // Ctrl-C (or a KeyboardInterrupt from the callback): the best model so
    // far rides on the exception, as e.model.
    if (progress.error->matches(PyExc_KeyboardInterrupt)) progress.error->value().attr("model") = py::cast(out);
    throw *progress.error;
  }
  return out;
}

}  // namespace

void bind_train(py::module_& m) {
  m.def(
      "train",
      [](const py::handle& data, const std::string& model, int inducing, const std::string& encoding,
         std::optional<bool> back_constraints, const std::string& dynamics, int iterations, int latent_dim, bool plain,
         const std::string& optimizer, const std::string& scales, bool balanced, int every, int threads,
         const py::object& callback) {
        // Unset: on for clips, off for a matrix or the plain GPLVM (as the CLI).
        const bool bc = back_constraints.value_or(model::default_back_constraints(is_clips(data), plain));
        TrainArgs a{model, inducing, encoding, bc, dynamics, balanced, iterations,
                    latent_dim, plain, optimizer, scales, every, threads};
        return train(data, a, callback);
      },
      py::arg("data"), py::kw_only(), py::arg("model") = "auto", py::arg("inducing") = gp::kDefaultInducing,
      py::arg("encoding") = motion::encoding_name(model::kDefaultEncoding),
      py::arg("back_constraints") = py::none(), py::arg("dynamics") = "none",
      py::arg("iterations") = model::kDefaultIterations, py::arg("latent_dim") = model::kDefaultLatentDim, py::arg("plain") = false,
      py::arg("optimizer") = "auto", py::arg("scales") = "joint", py::arg("balanced") = false, py::arg("every") = 1,
      py::arg("threads") = 0, py::arg("callback") = py::none(),
      R"(Train a Scaled GPLVM, as `posemap train`, and return the Model.

data: a Clip or a list of Clips on one skeleton (retargeted as the CLI does), or a
  2-D array (rows x features; a matrix model, as `posemap train --matrix`).
model: 'auto' (sparse above 1000 rows unless dynamics), 'dense' or 'sparse';
  inducing: M of the sparse model.  encoding: 'continuous' or 'paper'.
back_constraints (default: on for clips, off for a matrix or plain=True),
  dynamics ('none', '1', '2'), balanced, plain, scales
  ('joint', 'profile'), optimizer ('auto', 'scg', 'lbfgs'), iterations,
  latent_dim, every (keep every K-th frame), threads (0: by size).
callback(iteration, objective): called after every iteration; return False to
  stop there (the model so far is returned).
The GIL is released while training.  Ctrl-C stops at the next iteration and
raises KeyboardInterrupt with the best model so far as its `model` attribute.)");
}

}  // namespace posemap::python
