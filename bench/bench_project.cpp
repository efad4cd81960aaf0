// Sparse projection at library scale (issue 29 part 3): frames per second of
// gp::project_features on a sparse model (M = 200) of the N-row tiled bench
// matrix (large3459's rows repeated with jitter of 1e-3 × each column's
// spread, as bench_gp), trained for a few L-BFGS iterations.  The frames are
// poses the model never saw: the mean of two training rows a few apart plus
// noise.  Printed per N: the starts from the inducing inputs' cells (the
// default) on 1 thread and on all threads (and whether the two agree to the
// last bit), and the old exhaustive starts (a pass over all N rows per
// frame) on 1 thread for speed and accuracy: the rms scaled feature error of
// the answers and how often the cells' φ is within 1e-6 of the exhaustive one;
// and the cells' set-up time per call alone.
//   build/bench/bench_project [N...]     (default 10000 100000; 1000000 takes minutes to set up)
//   build/bench/bench_project --motion   `posemap project`'s path (model::project_poses) on a
//                                        100,000-row sparse motion model (cmu_max/131_01 repeated,
//                                        as bench_maps), with and without the joint guard
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gp/projection.h"
#include "model/projection.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"
#include "gp/sparse_sgplvm.h"

#include "bench_matrices.h"

namespace {

using namespace posemap;

using posemap::bench::read_matrix_file;
using posemap::bench::tiled;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void run(const Eigen::MatrixXd& base, Eigen::Index N, int frames, int exhaustive_frames) {
  const Eigen::MatrixXd Y = tiled(base, N);
  auto t0 = std::chrono::steady_clock::now();
  gp::SgplvmOptions o;
  o.warn = [](const std::string&) {};
  gp::SparseOptions so;
  so.inducing = 200;
  gp::SparseSgplvm m = gp::SparseSgplvm::initialise(Y, o, so);
  gp::TrainOptions t;
  t.optimizer = gp::OptimizerKind::Lbfgs;
  t.optimizer_options.max_iterations = 10;
  t.threads = 2;
  m.train(t);
  const double setup = seconds_since(t0);
  // Unseen poses: between two rows of one stretch of the base, plus noise.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  Eigen::RowVectorXd sd = (Y.colwise().squaredNorm() / static_cast<double>(N)).cwiseSqrt();
  Eigen::MatrixXd F(frames, Y.cols());
  for (int f = 0; f < frames; ++f) {
    const Eigen::Index a = (static_cast<Eigen::Index>(f) * 7919) % (base.rows() - 4);
    F.row(f) = 0.5 * (Y.row(a) + Y.row(a + 3)) + m.mean().transpose();
    for (Eigen::Index k = 0; k < F.cols(); ++k) F(f, k) += 0.02 * sd(k) * normal(rng);
  }
  const Eigen::VectorXd w2 = m.scales().array().square();
  auto error = [&](const Eigen::MatrixXd& X, const Eigen::MatrixXd& poses) {
    Eigen::MatrixXd P;
    m.predict(X, &P, nullptr);
    return std::sqrt(((P - poses).array().square().rowwise() * w2.transpose().array()).sum() /
                     static_cast<double>(poses.size()));
  };
  fmt::print("N = {} (M = 200, D = {}; model set up and trained 10 iterations in {:.1f} s), {} unseen frames:\n", N,
             Y.cols(), setup, frames);
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  {
    // No frames: the per-call set-up alone (the cells; part of every figure below).
    gp::ProjectOptions po;
    po.threads = hw;
    auto t1 = std::chrono::steady_clock::now();
    gp::project_features(m, F.topRows(0), po);
    fmt::print("  set-up of the cells per call ({} threads): {:.1f} ms\n", hw, 1000 * seconds_since(t1));
  }
  Eigen::MatrixXd serial;
  for (int threads : {1, hw}) {
    gp::ProjectOptions po;
    po.threads = threads;
    auto t1 = std::chrono::steady_clock::now();
    Eigen::MatrixXd X = gp::project_features(m, F, po);
    const double s = seconds_since(t1);
    std::string same;
    if (threads == 1) serial = X;
    else same = X == serial ? ", equal to 1 thread's to the last bit" : ", DIFFERS from 1 thread's";
    fmt::print("  cell starts, {} thread(s):      {:8.0f} frames/s  rms scaled error {:.5g}{}\n", threads,
               frames / s, error(X, F), same);
  }
  // The exhaustive starts on the first frames only (they pass over all N rows each).
  const Eigen::MatrixXd Fe = F.topRows(exhaustive_frames);
  gp::ProjectOptions pe;
  pe.threads = 1;
  pe.exhaustive_starts = true;
  auto t2 = std::chrono::steady_clock::now();
  const Eigen::MatrixXd Xe = gp::project_features(m, Fe, pe);
  const double s = seconds_since(t2);
  // φ of both answers per frame (the objective both minimise).
  const gp::GridBasis g = m.grid_basis();
  const gp::ProjectionBasis basis{*g.points, *g.quad, *g.weights, m.kernel(), m.modelled_features(), 0.0};
  int as_good = 0;
  for (int f = 0; f < exhaustive_frames; ++f) {
    const Eigen::RowVectorXd yc = Fe.row(f) - m.mean().transpose();
    const double pc = gp::projection_phi(basis, yc, w2, serial.row(f).transpose(), nullptr);
    const double px = gp::projection_phi(basis, yc, w2, Xe.row(f).transpose(), nullptr);
    if (pc <= px + 1e-6 * std::max(1.0, std::abs(px))) ++as_good;
  }
  fmt::print("  exhaustive starts, 1 thread:  {:8.0f} frames/s  rms scaled error {:.5g} (cells {:.5g} on these {}); "
             "cells' φ as low on {} of {}\n",
             exhaustive_frames / s, error(Xe, Fe), error(serial.topRows(exhaustive_frames), Fe), exhaustive_frames,
             as_good, exhaustive_frames);
}

// The command's path on a motion model: x*(y) and the joint guard
// (model/projection.cpp), 1000 frames of the clip with noise.
int motion_model() {
  const std::filesystem::path f = std::filesystem::path(POSEMAP_BENCH_MOCAP_DIR) / "cmu_max/131_01.bvh";
  if (!std::filesystem::exists(f)) {
    fmt::print("{} absent: skipped\n", f.string());
    return 0;
  }
  const motion::Clip clip = motion::read_bvh(f);
  const motion::Dataset data = motion::build_dataset(std::vector<motion::Clip>(101, clip), {});
  motion::Encoding enc = motion::Encoding::fit(motion::EncodingKind::Continuous, data);
  const Eigen::MatrixXd Y = enc.encode(data);
  gp::SgplvmOptions so;
  so.warn = [](const std::string&) {};
  auto g = std::make_shared<gp::SparseSgplvm>(gp::SparseSgplvm::initialise(Y, so, {}));
  const model::PoseModel m(data.skeleton, data.frame_time, data.segments, enc, g);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  const Eigen::RowVectorXd sd = ((Y.rowwise() - Y.colwise().mean()).colwise().squaredNorm() /
                                 static_cast<double>(Y.rows())).cwiseSqrt();
  Eigen::MatrixXd F = Y.topRows(1000);
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    for (Eigen::Index k = 0; k < F.cols(); ++k) F(i, k) += 0.02 * sd(k) * normal(rng);
  fmt::print("motion model: {} rows × {} features, M = {}; 1000 frames of the clip plus noise:\n", g->rows(),
             g->features(), g->inducing());
  for (bool guard : {false, true}) {
    gp::ProjectOptions po;
    po.threads = 2;
    po.sequential = true;
    auto t0 = std::chrono::steady_clock::now();
    model::project_poses(m, F, po, guard);
    fmt::print("  model::project_poses, 2 threads, joint guard {}: {:8.0f} frames/s\n", guard ? "on " : "off",
               static_cast<double>(F.rows()) / seconds_since(t0));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--motion") return motion_model();
  const char* env = std::getenv("POSEMAP_BENCH_DIR");
  const std::filesystem::path dir = env ? env : POSEMAP_BENCH_DATA_DIR;
  const Eigen::MatrixXd base = read_matrix_file(dir / "large3459.txt");
  if (base.rows() == 0) {
    fmt::print("large3459 absent in {}: skipped\n", dir.string());
    return 0;
  }
  std::vector<Eigen::Index> sizes;
  for (int i = 1; i < argc; ++i) sizes.push_back(std::atoll(argv[i]));
  if (sizes.empty()) sizes = {10000, 100000};
  for (Eigen::Index N : sizes) run(base, N, 2000, N > 200000 ? 50 : 200);
  return 0;
}
