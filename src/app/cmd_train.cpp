// posemap train INPUT... -o MODEL: fits the Scaled GPLVM (method.md §3) to BVH
// clips (or, with --matrix, to any numeric matrix) and writes one model file.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "app/cli_options.h"
#include "app/cmd_train_inputs.h"
#include "app/commands.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "base/interrupt.h"
#include "base/progress.h"
#include "base/utf8.h"
#include "model/pose_model.h"
#include "gp/gpdm.h"
#include "gp/sgplvm.h"
#include "gp/sparse_sgplvm.h"
#include "gp/train_estimate.h"
#include "model/train_plan.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/retarget.h"
#include "motion/encoding.h"

namespace posemap::app {
namespace {

struct TrainArgs {
  std::vector<std::string> inputs;
  std::string output;
  std::string matrix;
  int every = 1;
  std::vector<std::string> frames;
  std::string encoding = motion::encoding_name(model::kDefaultEncoding);
  int latent_dim = model::kDefaultLatentDim;
  int iterations = model::kDefaultIterations;
  std::string optimizer = "auto";
  std::string scales = "joint";
  bool plain = false;
  bool back_constraints = model::kDefaultBackConstraints;
  bool back_constraints_given = false;  // --back-constraints or --no-back-constraints on the command line
  std::string dynamics = "none";  // GPDM: none, 1 or 2 (method.md §3.1)
  bool balanced = false;
  bool json = false;
  int threads = 0;
  std::string model = "auto";
  int inducing = gp::kDefaultInducing;
  std::string skeleton;   // reference skeleton (BVH) to retarget the clips to
  std::string joint_map;  // JSON clip joint name → reference joint name
  double checkpoint = 0;  // seconds between checkpoints (0: none)
  double max_hours = 12;  // a run estimated longer is refused (0: no limit)
  std::string resume;     // a model (or checkpoint) to continue training
};

std::atomic<bool> g_stop{false};

constexpr const char* kSparseDynamics =
    "--dynamics needs the dense model (the sparse model has no dynamics term): give --model dense (or leave "
    "--model auto, which keeps the dense model for dynamics), or drop --dynamics to train the sparse model";

// Real rigs have at most a few hundred joints and End Sites; 5,000 siblings
// once ran train for minutes at 3.5 GB with nothing printed.  The reader
// takes wide files (inspect, convert); training refuses them here.
constexpr std::size_t kMaxTrainJoints = 2000;
void check_rig_size(const motion::Clip& clip, const std::string& path) {
  if (clip.skeleton.joints.size() > kMaxTrainJoints)
    fail("{}: {} joints and End Sites; posemap trains on skeletons of at most {} (a motion-capture rig has a few "
         "dozen)", path, clip.skeleton.joints.size(), kMaxTrainJoints);
}

// --checkpoint: the model so far is written to -o (atomically) every so
// many seconds, so a run killed later can go on with --resume -o.  Its
// record keeps what --resume needs to go on alike (back-constraints).  A
// checkpoint that cannot be written (a full disk for a moment) is a warning:
// the run goes on, and the final save says whether the model was kept.
using GpPtr = std::shared_ptr<const gp::LatentGp>;
void add_checkpoints(const TrainArgs& args, gp::TrainOptions& train, const std::function<model::PoseModel(GpPtr)>& wrap) {
  if (args.checkpoint <= 0) return;
  train.checkpoint_seconds = args.checkpoint;
  train.checkpoint = [&args, wrap, failed = std::make_shared<std::string>()](GpPtr g) {
    model::PoseModel m = wrap(std::move(g));
    m.set_training_info({{"checkpoint", true},
                         {"optimizer", args.optimizer},
                         {"mode", args.plain ? "plain" : "scaled"},
                         {"back_constraints", args.back_constraints}});
    try {
      m.save(args.output);
      if (!failed->empty()) {
        std::fputc('\n', stderr);
        print_note("checkpoint written again to ", args.output);
      }
      failed->clear();
    } catch (const std::exception& e) {
      if (*failed != e.what()) {  // once per cause, not every few seconds
        std::fputc('\n', stderr);
        print_note("warning: ", fmt::format("checkpoint not written: {}; training goes on", e.what()));
      }
      *failed = e.what();
    }
  };
}

// A resumed model goes on as it was trained: with back-constraints when its
// record says so (issue 25: --resume once dropped them silently), in the
// mode it was trained in.
void resume_as_trained(TrainArgs& args, const model::PoseModel& m) {
  const nlohmann::json& t = m.training_info();
  if (!t.is_object()) return;
  const auto bc = t.find("back_constraints");
  const bool recorded = bc != t.end() && bc->is_boolean();
  if (recorded && bc->get<bool>() && args.back_constraints_given && !args.back_constraints)
    print_note("note: ", args.resume + " was trained with back-constraints; training goes on with them");
  if (recorded && (bc->get<bool>() || !args.back_constraints_given)) args.back_constraints = bc->get<bool>();
  if (!recorded && !args.back_constraints_given) {
    print_note("note: ", args.resume + " does not record whether it was trained with back-constraints; training "
                         "goes on without them (give --back-constraints to go on with them)");
    args.back_constraints = false;
  }
  if (const auto mode = t.find("mode"); mode != t.end() && *mode == "plain") args.plain = true;
}

// --resume MODEL: the model's own data and parameters are the start; no
// clips are read.  Writing the continuation over MODEL is allowed.
std::optional<model::PoseModel> load_resume(const TrainArgs& args) {
  if (args.resume.empty()) return std::nullopt;
  if (!args.inputs.empty() || !args.matrix.empty() || !args.frames.empty() || args.every != 1)
    fail("--resume {}: the model holds its training data; give no clips, --matrix, --frames or --every",
         args.resume);
  model::PoseModel m = model::PoseModel::load(args.resume);
  forget_input(args.resume);
  return m;
}

// The model around trained GP parameters: the resumed model's skeleton and
// segments, or a matrix model.
model::PoseModel rewrap(const model::PoseModel& like, GpPtr g) {
  if (!like.has_motion()) return model::PoseModel::matrix_model(like.segments(), std::move(g));
  return model::PoseModel(like.skeleton(), like.frame_time(), like.segments(), like.encoding(), std::move(g));
}

// Continues training the resumed model's GP (dense or sparse) from its own
// parameters; the options it was trained with (scales, inducing inputs) are
// in the model.
GpPtr train_resumed(const model::PoseModel& m, const std::string& path, const gp::TrainOptions& train,
                    gp::TrainReport& report) {
  if (const auto* d = dynamic_cast<const gp::Sgplvm*>(&m.gp())) {
    auto g = std::make_shared<gp::Sgplvm>(*d);
    report = g->train(train);
    return g;
  }
  if (const auto* s = dynamic_cast<const gp::SparseSgplvm*>(&m.gp())) {
    auto g = std::make_shared<gp::SparseSgplvm>(*s);
    report = g->train(train);
    return g;
  }
  fail("--resume {}: a {} model, which posemap cannot train further", path, gp::model_kind_name(m.gp().kind()));
}

int parse_int(std::string_view s, const std::string& what) {
  int v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || p != s.data() + s.size() || v < 0)
    fail("{}: '{}' is not a non-negative whole number", what, s);
  return v;
}

// "CLIP:A:B": CLIP is a clip's file stem or its 1-based position among the
// inputs; A:B 0-based frames (after a T-pose first frame is dropped), B
// excluded, either may be empty.
void apply_frames(const std::string& spec, const std::vector<motion::Clip>& clips,
                  motion::DatasetOptions& options) {
  auto last = spec.rfind(':');
  auto mid = last == std::string::npos || last == 0 ? std::string::npos : spec.rfind(':', last - 1);
  if (mid == std::string::npos)
    fail("--frames '{}': expected CLIP:A:B (clip name or number, first frame, end frame excluded)", spec);
  std::string clip = spec.substr(0, mid);
  int index = -1;
  for (std::size_t i = 0; i < clips.size(); ++i)
    if (clips[i].name == clip) index = static_cast<int>(i);
  if (index < 0 && !clip.empty() && clip.find_first_not_of("0123456789") == std::string::npos) {
    int n = parse_int(clip, "--frames '" + spec + "'");
    if (n >= 1 && n <= static_cast<int>(clips.size())) index = n - 1;
  }
  if (index < 0) {
    std::string names;
    for (const auto& c : clips) names += (names.empty() ? "" : ", ") + c.name;
    fail("--frames '{}': no input clip '{}' (the clips are: {})", spec, clip, names);
  }
  const motion::ClipSelection sel = motion::parse_frame_range(spec.substr(mid + 1));
  if (options.selections.size() < clips.size()) options.selections.resize(clips.size());
  if (options.selections[static_cast<std::size_t>(index)])
    fail("--frames '{}': clip '{}' already has a frame range", spec, clips[static_cast<std::size_t>(index)].name);
  options.selections[static_cast<std::size_t>(index)] = sel;
}

// BVH clips through the motion pipeline: read, trimmed (--frames),
// subsampled (--every), retargeted (--skeleton, --joint-map) and stacked.
motion::Dataset read_dataset(const TrainArgs& args) {
  motion::parse_encoding_name(args.encoding);  // an unknown name fails before the clips are read
  std::vector<motion::Clip> clips;
  clips = read_clips(args.inputs);
  for (const motion::Clip& c : clips) check_rig_size(c, c.source_path);
  motion::DatasetOptions dopt;
  dopt.every = args.every;
  for (const std::string& f : args.frames) apply_frames(f, clips, dopt);
  if (!args.skeleton.empty()) {
    dopt.reference = motion::read_bvh(args.skeleton).skeleton;
    dopt.reference_name = args.skeleton;
  }
  if (!args.joint_map.empty()) dopt.joint_map = motion::load_joint_map(args.joint_map);
  motion::Dataset data = motion::build_dataset(clips, dopt);
  for (const std::string& n : data.notes) print_note("note: ", n);
  return data;
}

// Saves the model to -o; when that fails after all (a full disk), the model
// is not lost: it goes to $TMPDIR/posemap-rescue-PID.json, the error says
// where, and the command still fails.
void save_or_rescue(const model::PoseModel& model, const std::string& output) {
  try {
    model.save(output);
  } catch (const std::exception& e) {
    const std::filesystem::path rescue =
        std::filesystem::temp_directory_path() / fmt::format("posemap-rescue-{}.json", ::getpid());
    try {
      model.save(rescue);
    } catch (const std::exception& again) {
      fail("{}; the trained model could not be saved to {} either: {}", e.what(), rescue.string(), again.what());
    }
    fail("{}; the trained model was saved to {} instead (move it into place, or go on with: posemap train "
         "--resume {} -o MODEL)", e.what(), rescue.string(), rescue.string());
  }
}

// Saves the model with its training record and prints the summary (or
// JSON): to stdout, or to stderr when the model itself went to stdout (-o -).
void write_and_report(const TrainArgs& args, model::PoseModel& model, const gp::TrainReport& report,
                      const motion::Dataset* data, bool interrupted) {
  const gp::LatentGp& gp = model.gp();
  // L_GP of method.md §3 at the final parameters (in plain mode w = 1).
  double l_gp = report.peer_objective + std::log(gp.alpha() * gp.beta() * gp.gamma()) -
                static_cast<double>(gp.rows()) * gp.scales().array().log().sum();

  nlohmann::json info = {{"optimizer", gp::optimizer_name(report.optimizer)},
                         {"model", gp::model_kind_name(gp.kind())},
                         {"mode", args.plain ? "plain" : "scaled"},
                         {"back_constraints", args.back_constraints},
                         {"dynamics", gp.dynamics() ? gp.dynamics()->name() : "none"},
                         {"iterations", report.iterations},
                         {"evaluations", report.evaluations},
                         {"seconds", report.seconds},
                         {"stop_reason", gp::stop_reason_name(report.reason)},
                         {"initial_objective", report.initial_objective},
                         {"objective", report.objective},
                         {"L_GP", l_gp},
                         {"E", report.peer_objective}};
  const model::TrajectoryTears tears = data ? model::trajectory_tears(model) : model::TrajectoryTears{};
  if (data) info["trajectory_tears"] = {{"tears", tears.tears}, {"steps", tears.steps}};
  // Paths and notes as UTF-8 (JSON cannot hold a Latin-1 file name).
  if (data && !data->notes.empty()) {
    info["retargeted"] = nlohmann::json::array();
    for (const std::string& n : data->notes) info["retargeted"].push_back(escape_non_utf8(n));
  }
  if (!args.resume.empty()) info["resumed_from"] = escape_non_utf8(args.resume);
  model.set_training_info(info);
  save_or_rescue(model, args.output);

  FILE* summary = is_stdout_path(args.output) ? stderr : stdout;
  if (args.json) {
    nlohmann::json out = info;
    out["model"] = escape_non_utf8(args.output);
    out["rows"] = gp.rows();
    out["features"] = gp.features();
    out["latent_dim"] = gp.latent_dim();
    out["alpha"] = gp.alpha();
    out["beta"] = gp.beta();
    out["gamma"] = gp.gamma();
    out["interrupted"] = interrupted;
    std::fprintf(summary, "%s\n", out.dump(2).c_str());
  } else {
    std::string text = fmt::format("wrote {}: {} rows × {} features, latent dimension {}, {} model{}\n"
                                   "{} {} iterations ({} evaluations, {:.2f} s, {}): L_GP {:.6g}, E {:.6g} "
                                   "(from {:.6g})\nα {:.6g}, β {:.6g} (noise variance {:.3g}), γ {:.6g}\n",
                                   args.output, gp.rows(), gp.features(), gp.latent_dim(),
                                   args.plain ? "plain" : "scaled",
                                   gp.dynamics() ? ", GPDM dynamics " + gp.dynamics()->name() : std::string(),
                                   gp::optimizer_name(report.optimizer), report.iterations,
                                   report.evaluations, report.seconds, gp::stop_reason_name(report.reason), l_gp,
                                   report.peer_objective, report.initial_objective, gp.alpha(), gp.beta(),
                                   1.0 / gp.beta(), gp.gamma());
    if (data)
      text += fmt::format("trajectories: {} of {} steps between consecutive frames jump over 10 % of the latent "
                          "box{}\n",
                          tears.tears, tears.steps,
                          tears.tears > 0 && !args.back_constraints ? " (--back-constraints keeps clips in one piece)"
                                                                     : "");
    print_text(summary, text);
  }
}

// What can be refused before anything is read.  The output first: its
// folder must exist and take a file now, not after the last iteration
// (issue 25: a missing or read-only folder lost the whole run).
void check_args(const TrainArgs& args) {
  if (args.latent_dim < 1) fail("--latent-dim {}: expected at least 1", args.latent_dim);
  if (args.iterations < 0) fail("--iterations {}: expected at least 0", args.iterations);
  if (args.every < 1) fail("--every {}: expected a whole number of at least 1", args.every);
  if (args.scales != "joint" && args.scales != "profile")
    fail("--scales '{}': expected joint or profile", args.scales);
  check_output_writable(args.output);
  if (args.checkpoint < 0) fail("--checkpoint {}: expected seconds > 0", args.checkpoint);
  if (!(args.max_hours >= 0) || !std::isfinite(args.max_hours))
    fail("--max-hours {}: expected hours ≥ 0 (0: no limit)", args.max_hours);
  if (args.checkpoint > 0 && is_stdout_path(args.output))
    fail("--checkpoint writes the model so far to -o: give a file, not -o -");
  if (!args.matrix.empty() && !args.inputs.empty())
    fail("give either BVH clips or --matrix FILE, not both");
  if (args.resume.empty() && args.matrix.empty() && args.inputs.empty())
    fail("nothing to train on: give BVH clips or --matrix FILE");
  if (!args.matrix.empty() && (!args.frames.empty() || args.every != 1))
    fail("--frames and --every apply to BVH clips, not to --matrix; keep every K-th row of the matrix yourself "
         "(for example awk 'NR % K == 1' {} > fewer.txt)",
         args.matrix);
  if (args.model == "sparse" && args.dynamics != "none") fail("{}", kSparseDynamics);
}

// The training itself: the resumed model further, or a new one of the clips
// or the matrix (with checkpoints if asked).
model::PoseModel train_model(const TrainArgs& args, const std::optional<model::PoseModel>& resumed,
                             const std::optional<motion::Dataset>& data, const Eigen::MatrixXd& Y,
                             const gp::SgplvmOptions& options, gp::TrainOptions& train,
                             const gp::ModelChoice& choice, gp::TrainReport& report) {
  if (resumed) {
    add_checkpoints(args, train, [&](GpPtr g) { return rewrap(*resumed, std::move(g)); });
    return rewrap(*resumed, train_resumed(*resumed, args.resume, train, report));
  }
  if (data) {
    const motion::EncodingKind enc_kind = motion::parse_encoding_name(args.encoding);
    if (args.checkpoint > 0) {
      auto enc = std::make_shared<motion::Encoding>(motion::Encoding::fit(enc_kind, *data));
      add_checkpoints(args, train, [&data, enc](GpPtr g) {
        return model::PoseModel(data->skeleton, data->frame_time, data->segments, *enc, std::move(g));
      });
    }
    model::TrainedPoseModel t = model::train_pose_model(*data, enc_kind, options, train, choice);
    report = t.report;
    return std::move(t.model);
  }
  motion::Segment seg;
  seg.name = escape_non_utf8(std::filesystem::path(args.matrix).stem().string());
  seg.rows = static_cast<int>(Y.rows());
  add_checkpoints(args, train, [seg](GpPtr g) { return model::PoseModel::matrix_model({seg}, std::move(g)); });
  gp::TrainedGp g = gp::train_latent_gp(Y, options, train, choice);
  report = g.report;
  return model::PoseModel::matrix_model({seg}, std::move(g.gp));
}

// A run over --max-hours: the estimate, and what would fit in its words.
std::string too_long(const TrainArgs& args, const model::TrainPlan& plan) {
  std::vector<std::string> ways;
  if (plan.fits.iterations > 0) ways.push_back(fmt::format("--iterations {}", plan.fits.iterations));
  if (plan.fits.every > 0) ways.push_back(fmt::format("--every {}", plan.fits.every * std::max(1, args.every)));
  if (plan.fits.sparse) ways.push_back(fmt::format("--model sparse (about {})", gp::describe_time(*plan.fits.sparse)));
  ways.push_back(fmt::format("--max-hours {:.0f} to accept it", std::ceil(plan.estimate.seconds / 3600.0)));
  std::string list;
  for (std::size_t i = 0; i < ways.size(); ++i) list += (i == 0 ? "" : i + 1 == ways.size() ? " or " : ", ") + ways[i];
  return fmt::format("this run would take about {}, over --max-hours {:g} ({}); give {}",
                     gp::describe_time(plan.estimate), args.max_hours, gp::describe(plan.estimate), list);
}

// The GP for `rows` × `features` (choice.kind resolved) and what training
// it will cost; throws Error when it would not fit in memory, advising only
// what this run can take (no --every for a matrix, no sparse model with
// dynamics).
gp::TrainEstimate plan_training(const TrainArgs& args, const gp::SgplvmOptions& options,
                                const std::optional<model::PoseModel>& resumed, long long rows, int features,
                                gp::ModelChoice& choice) {
  model::TrainRequest req;
  req.rows = rows;
  req.features = features;
  req.latent_dim = args.latent_dim;
  req.iterations = args.iterations;
  req.threads = args.threads;
  req.choice = choice;
  req.dynamics = options.dynamics.order > 0;
  req.back_constraints = args.back_constraints;
  if (resumed) {
    req.resumed = resumed->gp().kind();
    if (const auto* s = dynamic_cast<const gp::SparseSgplvm*>(&resumed->gp())) req.choice.inducing = s->inducing();
  }
  req.advice.every = args.matrix.empty() && !resumed;
  req.max_hours = args.max_hours;
  const model::TrainPlan plan = model::plan_training(req, gp::available_memory_bytes());
  if (plan.refusal == model::Refusal::SparseDynamics) fail("{}", kSparseDynamics);
  if (plan.refusal == model::Refusal::TooLong) fail("{}", too_long(args, plan));
  choice = plan.choice;
  return plan.estimate;
}

void run_train(const TrainArgs& given) {
  check_args(given);
  gp::OptimizerKind optimizer = gp::parse_optimizer_name(given.optimizer);
  TrainArgs args = given;
  std::optional<model::PoseModel> resumed = load_resume(args);
  if (resumed) resume_as_trained(args, *resumed);
  else if (!args.back_constraints_given)
    args.back_constraints = model::default_back_constraints(args.matrix.empty(), args.plain);

  gp::SgplvmOptions options;
  options.dynamics = gp::parse_dynamics(args.dynamics);
  if (args.balanced) {
    if (options.dynamics.order == 0) fail("--balanced weighs the dynamics term: give it with --dynamics 1 or 2");
    options.dynamics.balanced = true;
  }
  if (!args.resume.empty() && options.dynamics.order > 0)
    fail("--dynamics with --resume: the model keeps the dynamics it was trained with");
  options.latent_dim = args.latent_dim;
  options.plain = args.plain;
  options.scales = args.scales == "joint" ? gp::ScaleMode::Joint : gp::ScaleMode::Profile;
  gp::TrainOptions train;
  train.optimizer = optimizer;
  train.threads = args.threads;
  train.back_constraints = args.back_constraints;
  train.optimizer_options.max_iterations = args.iterations;

  gp::ModelChoice choice;
  choice.kind = gp::parse_model_kind(args.model);
  choice.inducing = args.inducing;
  if (args.inducing < 1) fail("--inducing {}: expected at least 1", args.inducing);

  // The data: a plain matrix (its cost estimated from its first rows and
  // its size before the rest is read), or BVH clips through the motion pipeline.
  Eigen::MatrixXd Y;
  std::optional<motion::Dataset> data;
  if (resumed) {
    // Nothing to read: the sizes below come from the model.
  } else if (!args.matrix.empty()) {
    Y = read_matrix(args.matrix, [&](long long rows, long long cols) {
      gp::ModelChoice c = choice;
      plan_training(args, options, resumed, rows, static_cast<int>(cols), c);
    });
  } else {
    data = read_dataset(args);
  }
  check_output_path(args.output);  // now also: not one of the inputs just read

  // What training will cost, before anything large is allocated (the
  // features of a motion model number about the skeleton's channels).
  const long long rows = resumed ? resumed->gp().rows() : data ? data->rows() : Y.rows();
  const int feature_count = resumed ? resumed->gp().features()
                            : data  ? data->skeleton.channel_count
                                    : static_cast<int>(Y.cols());
  const gp::TrainEstimate estimate = plan_training(args, options, resumed, rows, feature_count, choice);
  std::fprintf(stderr, "posemap: training a %s\n", gp::describe(estimate).c_str());

  Progress progress(data ? fmt::format("training {} frames", data->rows())
                         : fmt::format("training {}×{}", Y.rows(), Y.cols()),
                    args.iterations);
  train.optimizer_options.callback = [&](const gp::IterationInfo& info) {
    progress.update(info.iteration, fmt::format("objective {:.6g} |g| {:.3g}", info.objective, info.gradient_norm));
    return true;
  };
  g_stop = false;
  train.optimizer_options.stop = &g_stop;
  // Ctrl-C, SIGTERM or SIGHUP: stop at the next step and write the best
  // model so far; a second one ends the program (base/interrupt.h).
  SoftStop soft_stop(&g_stop);
  gp::TrainReport report;
  model::PoseModel model = train_model(args, resumed, data, Y, options, train, choice, report);
  bool interrupted = report.reason == gp::StopReason::Stopped && g_stop.load();
  progress.finish(interrupted ? fmt::format("interrupted at iteration {}; writing the best model so far "
                                            "(continue with: posemap train --resume {} -o MODEL)",
                                            report.iterations, args.output)
                              : std::string());
  write_and_report(args, model, report, data ? &*data : nullptr, interrupted);
  // Stopped by a signal: the model is written, and the run still ends as
  // stopped (130 / 143 / 129), so `train && next` does not go on (issue 25).
  if (g_stop.load() && soft_stop_signal() != 0) throw EndBySignal{soft_stop_signal()};
}

}  // namespace

void add_train_command(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  auto* cmd = app.add_subcommand("train", "Train a Scaled GPLVM on BVH clips (or a numeric matrix) and write a model file");
  cmd->add_option("inputs", args->inputs,
                  "BVH clips sharing one skeleton, or folders: every .bvh under them (clips of another rig "
                  "are skipped and reported)");
  cmd->add_option("-o,--output", args->output, "Model file to write (JSON)")->required();
  cmd->add_option("--matrix", args->matrix,
                  "Train on a numeric matrix instead (whitespace- or comma-separated, one row per point; read in "
                  "blocks, its memory estimated from its first rows and size), or a NumPy .npy file (2-D float64)");
  cmd->add_option("--every", args->every, "Keep every K-th frame");
  cmd->add_option("--frames", args->frames, "CLIP:A:B frame range of one clip (name or 1-based number; repeatable)");
  cmd->add_option("--encoding", args->encoding, "Feature encoding: continuous (exponential maps, root height and planar velocity; the default) or paper (every channel as in the file, eq. (1)-(2))")->capture_default_str();
  cmd->add_option("--latent-dim", args->latent_dim, "Latent dimension q")->capture_default_str();
  cmd->add_option("--iterations", args->iterations, "Optimiser iterations")->capture_default_str();
  cmd->add_option("--max-hours", args->max_hours,
                  "Refuse a run whose estimate is longer, saying what would fit (0: no limit)")
      ->capture_default_str();
  cmd->add_option("--optimizer", args->optimizer,
                  "auto (SCG for the dense model, L-BFGS for the sparse one), scg or lbfgs")
      ->capture_default_str();
  cmd->add_option("--scales", args->scales,
                  "Scaled model: optimise the scales w jointly (joint) or at their closed form (profile)")
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, fmt::format("Threads (0: by problem size; at most {})", kMaxThreads))
      ->check(CLI::Range(0, kMaxThreads));
  cmd->add_option("--model", args->model,
                  fmt::format("GP: dense (exact, O(N^3)), sparse (M inducing inputs, O(N M^2)) or auto "
                              "(sparse above {} rows, unless --dynamics asks for the dense model)",
                              gp::kSparseAboveRows))
      ->capture_default_str();
  cmd->add_option("--inducing", args->inducing, "Inducing inputs M of the sparse model")->capture_default_str();
  cmd->add_flag("--plain", args->plain, "Unscaled GPLVM of eq. (4), unit Gaussian prior on X only (as GPy/GPc)");
  auto* bc = cmd->add_flag("--back-constraints,!--no-back-constraints", args->back_constraints,
                           fmt::format("Train with X a smooth function of the data (x_i = sum_j a_j k(y_i, y_j); the "
                                       "sparse model: over M frames spread through the data), so clips' "
                                       "trajectories do not tear (default: {} for BVH clips, off for --matrix and --plain; "
                                       "--resume: as the model was trained)",
                                       model::kDefaultBackConstraints ? "on" : "off"));
  cmd->add_option("--dynamics", args->dynamics,
                  "GPDM dynamics on each clip's latent trajectory: none, 1 (x_t from x_t-1) or 2 (from x_t-1 and "
                  "x_t-2); dense model only (method.md 3.1)")
      ->capture_default_str();
  cmd->add_flag("--balanced", args->balanced,
                "With --dynamics: the balanced GPDM, the dynamics term weighted by D/q");
  cmd->add_option("--skeleton", args->skeleton,
                  "Reference skeleton (a BVH file) the clips are retargeted to (default: the first clip's)");
  cmd->add_option("--joint-map", args->joint_map,
                  "JSON {\"clip joint name\": \"reference joint name\", ...} for renamed joints");
  cmd->add_flag("--json", args->json, "Print a JSON summary");
  cmd->add_option("--checkpoint", args->checkpoint,
                  "Write the model so far to -o every SECONDS while training (continue a killed run with --resume)")
      ->check(finite_number() & CLI::Range(0.0, 1e9));
  cmd->add_option("--resume", args->resume,
                  "Continue training MODEL (a model or checkpoint file; its data are inside, so give no clips)");
  cmd->callback([args, bc] {
    args->back_constraints_given = bc->count() > 0;
    run_train(*args);
  });
}

}  // namespace posemap::app
