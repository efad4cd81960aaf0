// Held-out error of the inverse mapping on every rig of ../shared/mocap
// (issue 11, docs/inverse-mapping.md): the first 70% of a clip trains, the
// last 30% is mapped to the latent space and back; per-joint world error in
// cm (pelvis at the origin, heading removed), mean / p95, beside the nearest
// training frame and PCA to 2-D in the same (w-scaled) features.
//
//   bench_heldout                  both encodings, every rig
//   bench_heldout --encoding E     paper or continuous only
//   bench_heldout --no-floor       the plain inverse mapping (no noise floor)
//   bench_heldout --no-joint-guard x*(y) alone, without the joint-position guard (eq. I4)
//   bench_heldout --iterations N   SCG iterations (default 1000, as posemap train)
//   bench_heldout --starts N       nearest training frames each frame starts from (3)
//   bench_heldout --only TEXT      the rigs whose clip path contains TEXT
//   bench_heldout --sparse         issue 13's comparison instead: a sparse model
//                                  (M = 200) trained on every frame of the first
//                                  70% beside a dense one on every 4th (every 2nd
//                                  on the 24 Hz sprint), the same held-out frames
//                                  (every 2nd of the last 30%), continuous encoding
//   bench_heldout --sparse --same-rows  the auto crossover's question: dense and
//                                  sparse both on every frame of the first 70%
//   bench_heldout --sparse --back-constraints  a third column: the sparse model
//                                  with back-constraints (M centres)
//   bench_heldout --project-speed  posemap project's speed instead: 240 frames of
//                                  cmu_mb/02_01 on a 585-row model of 01_14,
//                                  without and with warm starts and threads
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "base/error.h"
#include "model/pose_model.h"
#include "gp/projection.h"
#include "model/heldout.h"
#include "motion/bvh.h"
#include "motion/dataset.h"

namespace {

std::filesystem::path mocap_dir() {
  if (const char* env = std::getenv("POSEMAP_MOCAP_DIR")) return env;
  return POSEMAP_BENCH_MOCAP_DIR;
}

struct Rig {
  const char* clip;  // under ../shared/mocap
  int every;         // keeps the training part at about 120-200 rows
};

int project_speed() {
  using namespace posemap;
  motion::DatasetOptions d;
  d.every = 4;
  motion::Dataset train = motion::build_dataset({motion::read_bvh(mocap_dir() / "cmu_mb" / "01_14.bvh")}, d);
  gp::TrainOptions to;
  to.optimizer_options.max_iterations = 30;
  model::PoseModel model = model::train_pose_model(train, motion::EncodingKind::Continuous, {}, to).model;
  motion::DatasetOptions q;
  q.reference = model.skeleton();
  q.selections.push_back(motion::ClipSelection{0, 240});
  motion::Dataset clip = motion::build_dataset({motion::read_bvh(mocap_dir() / "cmu_mb" / "02_01.bvh")}, q);
  Eigen::MatrixXd Y = model.encoding().encode(clip);
  std::printf("%s", fmt::format("project speed: {} frames on a {}-row model\n", Y.rows(), model.latent().rows()).c_str());
  struct Mode {
    const char* name;
    bool sequential;
    int threads;
  };
  Eigen::MatrixXd first;
  for (Mode mode : {Mode{"3 nearest starts, 1 thread (before)", false, 1},
                    Mode{"+ previous frame's point, 1 thread", true, 1},
                    Mode{"+ previous frame's point, all threads", true, 0}}) {
    gp::ProjectOptions o;
    o.sequential = mode.sequential;
    o.threads = mode.threads;
    auto t0 = std::chrono::steady_clock::now();
    Eigen::MatrixXd X = gp::project_features(model.gp(), Y, o);
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    Eigen::MatrixXd F;
    model.gp().predict(X, &F, nullptr);
    double err = std::sqrt((F - Y).squaredNorm() / static_cast<double>(Y.size()));
    std::printf("%s", fmt::format("  {:<40} {:8.1f} ms/frame   rms feature error {:.5g}\n", mode.name,
                                  1000 * s / static_cast<double>(Y.rows()), err)
                          .c_str());
  }
  return 0;
}

// A full-rate sparse model against a subsampled dense one on the same
// held-out frames (issue 13: "at least as well as the dense model trained on
// the same clips subsampled to fit").
int sparse_vs_dense(int iterations, const std::string& only, bool same_rows, bool back_constraints) {
  using namespace posemap;
  struct Long {
    const char* clip;
    int dense_every;
  };
  const std::vector<Long> rigs = {{"cmu_mb/01_14.bvh", 4},
                                  {"cmu_max/131_03.bvh", 4},
                                  {"cmu_daz/salsa_10.bvh", 4},
                                  {"bandai/dataset-1_dance-short_normal_001.bvh", 4},
                                  {"misc/sprint.bvh", 2}};
  std::printf("%s", fmt::format("\nsparse (M = 200, every frame) against dense ({}), continuous "
                                "encoding, {} iterations (dense: SCG, sparse: L-BFGS, the defaults);\n"
                                "held-out error in cm, mean / p95\n",
                                same_rows ? "every frame" : "every K-th frame", iterations)
                        .c_str());
  std::printf("%s", fmt::format("| {:<44} | {:>11} | {:>15} | {:>7} | {:>11} | {:>15} | {:>7} |{}\n", "clip",
                                "dense rows", "dense", "s", "sparse rows", "sparse", "s",
                                back_constraints ? fmt::format(" {:>15} | {:>7} |", "sparse + bc", "s") : "")
                        .c_str());
  std::printf("|%s|\n", std::string(130, '-').c_str());
  for (const Long& rig : rigs) {
    if (!only.empty() && std::string(rig.clip).find(only) == std::string::npos) continue;
    motion::Clip clip = motion::read_bvh(mocap_dir() / rig.clip);
    auto run = [&](gp::ModelKind kind, int train_every, bool bc = false) {
      model::HeldOutOptions o;
      o.back_constraints = bc;
      o.every = 2;
      o.train_every = train_every;
      o.model.kind = kind;
      o.iterations = iterations;
      o.cm_per_unit = model::shared_rig_cm_per_unit(rig.clip);
      o.project.threads = 0;
      return model::held_out_evaluation(clip, o);
    };
    model::HeldOutResult d = run(gp::ModelKind::Dense, same_rows ? 1 : rig.dense_every);
    model::HeldOutResult sp = run(gp::ModelKind::Sparse, 1);
    auto cell = [](const model::ErrorSummary& e) { return fmt::format("{:.2f} / {:.2f}", e.mean, e.p95); };
    bool met = sp.posemap.mean <= d.posemap.mean && sp.posemap.p95 <= d.posemap.p95;
    std::string bc_cells;
    if (back_constraints) {
      model::HeldOutResult b = run(gp::ModelKind::Sparse, 1, true);
      bc_cells = fmt::format(" {:>15} | {:>7.1f} |", cell(b.posemap), b.train_seconds);
    }
    std::printf("%s", fmt::format("| {:<44} | {:>11} | {:>15} | {:>7.1f} | {:>11} | {:>15} | {:>7.1f} |{} {}\n",
                                  rig.clip, d.train_rows, cell(d.posemap), d.train_seconds, sp.train_rows,
                                  cell(sp.posemap), sp.train_seconds, bc_cells, met ? "target met" : "TARGET MISSED")
                          .c_str());
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace posemap;
  std::vector<std::string> encodings = {"paper", "continuous"};
  bool floor = true;
  bool guard = true;
  int iterations = 1000;
  int starts = 3;
  std::string only;
  bool speed = false;
  bool sparse = false;
  bool same_rows = false;
  bool back_constraints = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--encoding") && i + 1 < argc) encodings = {argv[++i]};
    else if (!std::strcmp(argv[i], "--no-floor")) floor = false;
    else if (!std::strcmp(argv[i], "--no-joint-guard")) guard = false;
    else if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) iterations = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--starts") && i + 1 < argc) starts = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) only = argv[++i];
    else if (!std::strcmp(argv[i], "--project-speed")) speed = true;
    else if (!std::strcmp(argv[i], "--sparse")) sparse = true;
    else if (!std::strcmp(argv[i], "--same-rows")) same_rows = true;
    else if (!std::strcmp(argv[i], "--back-constraints")) back_constraints = true;
    else {
      std::fprintf(stderr, "usage: bench_heldout [--encoding paper|continuous] [--no-floor] [--no-joint-guard] [--iterations N] [--starts N] [--only CLIP] [--project-speed] [--sparse [--same-rows] [--back-constraints]]\n");
      return 2;
    }
  }
  if (!std::filesystem::is_directory(mocap_dir())) {
    std::fprintf(stderr, "bench_heldout: %s is absent (../shared/mocap beside the clone)\n", mocap_dir().c_str());
    return 1;
  }
  if (speed || sparse) {
    try {
      return speed ? project_speed() : sparse_vs_dense(iterations, only, same_rows, back_constraints);
    } catch (const Error& e) {
      std::fprintf(stderr, "bench_heldout: %s\n", e.what());
      return 1;
    }
  }
  const std::vector<Rig> rigs = {{"cmu_mb/49_04.bvh", 1},
                                 {"cmu_max/131_03.bvh", 4},
                                 {"cmu_daz/02_03.bvh", 1},
                                 {"bandai/dataset-1_walk_normal_001.bvh", 1},
                                 {"misc/sprint.bvh", 2}};
  try {
    for (const std::string& name : encodings) {
      std::printf("%s", fmt::format("\nencoding {}, noise floor {}, joint guard {}, {} SCG iterations; cm, mean / p95\n",
                                    name, floor ? "on" : "off", guard ? "on" : "off", iterations)
                            .c_str());
      std::printf("%s", fmt::format("| {:<38} | {:>5} | {:>15} | {:>15} | {:>15} | {:>13} | {:>6} |\n", "clip (rig)",
                                    "train", "posemap", "nearest frame", "PCA-2", "training fit", "s")
                            .c_str());
      std::printf("|%s|\n", std::string(130, '-').c_str());
      for (const Rig& rig : rigs) {
        if (!only.empty() && std::string(rig.clip).find(only) == std::string::npos) continue;
        auto t0 = std::chrono::steady_clock::now();
        motion::Clip clip = motion::read_bvh(mocap_dir() / rig.clip);
        model::HeldOutOptions o;
        o.encoding = motion::parse_encoding_name(name);
        o.every = rig.every;
        o.iterations = iterations;
        o.cm_per_unit = model::shared_rig_cm_per_unit(rig.clip);
        o.project.noise_floor = floor;
        o.joint_guard = guard;
        o.project.threads = 0;
        o.project.starts = starts;
        model::HeldOutResult r = model::held_out_evaluation(clip, o);
        double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        auto cell = [](const model::ErrorSummary& e) { return fmt::format("{:.1f} / {:.1f}", e.mean, e.p95); };
        bool met = r.posemap.mean <= r.nearest.mean && r.posemap.p95 <= r.nearest.p95 &&
                   r.posemap.mean < r.pca2.mean && r.posemap.p95 < r.pca2.p95;
        std::printf("%s", fmt::format("| {:<38} | {:>5} | {:>15} | {:>15} | {:>15} | {:>13} | {:>6.1f} | {}\n",
                                      rig.clip, r.train_rows, cell(r.posemap), cell(r.nearest), cell(r.pca2),
                                      cell(r.fit), secs, met ? "target met" : "TARGET MISSED")
                              .c_str());
        std::fflush(stdout);
      }
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_heldout: %s\n", e.what());
    return 1;
  }
  return 0;
}
