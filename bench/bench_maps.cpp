// Pose-map speed (issue 4): all five maps from a trained model of ~1000 frames
// (CMU 131_01, 994 frames, 3dsMax rig) at 100×100 (target < 50 ms) and
// 512×512 (target < 1 s).  "maps" = batched prediction of f(x) + FK of every
// grid point + eqs. (9)-(10); the variants with h(x) add the σ²(x) the query
// and the latent picture need; "Height" is h(x) alone (compute_latent_field).
// DefaultMaps is compute_maps with the defaults (what `posemap maps` runs),
// on that model and on a 100,000-row sparse model (issue 13: < 50 ms).
// Times are wall clock; the CPU column is the whole process's (all threads).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <filesystem>
#include <memory>

#include "model/pose_model.h"
#include "gp/linalg.h"
#include "gp/sgplvm.h"
#include "gp/sparse_sgplvm.h"
#include "maps/map_spec.h"
#include "maps/latent_picture.h"
#include "maps/parts.h"
#include "maps/pose_maps.h"
#include "motion/bvh.h"
#include "motion/dataset.h"
#include "motion/encoding.h"

namespace {

using namespace posemap;

const model::PoseModel* model() {
  static std::unique_ptr<model::PoseModel> m = [] {
    std::filesystem::path f = std::filesystem::path(POSEMAP_BENCH_MOCAP_DIR) / "cmu_max/131_01.bvh";
    if (!std::filesystem::exists(f)) return std::unique_ptr<model::PoseModel>();
    motion::Clip clip = motion::read_bvh(f);
    motion::Dataset data = motion::build_dataset({clip}, {});
    motion::Encoding enc = motion::Encoding::fit(motion::EncodingKind::Paper, data);
    gp::SgplvmOptions so;
    so.warn = [](const std::string&) {};
    gp::Sgplvm g = gp::Sgplvm::initialise(enc.encode(data), so);
    gp::TrainOptions to;
    to.optimizer_options.max_iterations = 20;  // speed of the maps does not depend on convergence
    g.train(to);
    std::fprintf(stderr, "model: %d frames x %d features\n", g.rows(), g.features());
    return std::make_unique<model::PoseModel>(data.skeleton, data.frame_time, data.segments, enc, std::move(g));
  }();
  return m.get();
}

// Issue 13: a sparse model (M = 200) of 100,000 rows: 131_01 repeated 101
// times (the maps' cost depends on N and M, not on what the rows hold), at
// its PCA and k-means start (the speed does not depend on convergence).
const model::PoseModel* sparse_model() {
  static std::unique_ptr<model::PoseModel> m = [] {
    std::filesystem::path f = std::filesystem::path(POSEMAP_BENCH_MOCAP_DIR) / "cmu_max/131_01.bvh";
    if (!std::filesystem::exists(f)) return std::unique_ptr<model::PoseModel>();
    motion::Clip clip = motion::read_bvh(f);
    std::vector<motion::Clip> clips(101, clip);
    motion::Dataset data = motion::build_dataset(clips, {});
    motion::Encoding enc = motion::Encoding::fit(motion::EncodingKind::Continuous, data);
    gp::SgplvmOptions so;
    so.warn = [](const std::string&) {};
    auto g = std::make_shared<gp::SparseSgplvm>(gp::SparseSgplvm::initialise(enc.encode(data), so, {}));
    std::fprintf(stderr, "sparse model: %d rows x %d features, M = %d\n", g->rows(), g->features(), g->inducing());
    return std::make_unique<model::PoseModel>(data.skeleton, data.frame_time, data.segments, enc, std::move(g));
  }();
  return m.get();
}

// compute_maps with the defaults (balanced levels from the captured poses
// included), as `posemap maps` and the studio compute them.
void spec_maps(benchmark::State& state, const model::PoseModel* m, int grid) {
  if (!m) {
    state.SkipWithError("shared mocap folder absent");
    return;
  }
  maps::MapSpec spec;
  spec.base = "frame:131_01:100";
  spec.grid = grid;
  // The first maps of a model also reconstruct its training poses
  // (PoseModel::training_positions, kept for the next ones): timed apart.
  static std::map<const model::PoseModel*, double> first_ms;
  if (!first_ms.count(m)) {
    auto t0 = std::chrono::steady_clock::now();
    maps::compute_maps(*m, spec);
    first_ms[m] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["first_ms"] = first_ms[m];
  for (auto _ : state) {
    maps::PoseMaps maps = maps::compute_maps(*m, spec);
    benchmark::DoNotOptimize(maps.b[0].data());
  }
}

// What run() and stages() compute maps from: the automatic parts, a walking
// base pose and the grid's options.  The model's training poses are
// reconstructed on its first maps and kept (DefaultMaps reports that first
// call): done here, so not timed.
struct MapsInputs {
  maps::Parts parts;
  maps::BasePose base;
  maps::GridPoseOptions go;
};
MapsInputs maps_inputs(const model::PoseModel& m, int grid, bool heights, int threads) {
  MapsInputs in{maps::assign_parts(m.skeleton()), maps::resolve_base_pose(m, "frame:131_01:100"), {}};
  in.go.grid = grid;
  in.go.with_height = heights;
  in.go.threads = threads;
  m.training_positions(false);
  return in;
}

void run(benchmark::State& state, int grid, bool heights, int threads, const model::PoseModel* m = model()) {
  if (!m) {
    state.SkipWithError("shared mocap folder absent");
    return;
  }
  const MapsInputs in = maps_inputs(*m, grid, heights, threads);
  for (auto _ : state) {
    maps::GridPoses poses = maps::compute_grid_poses(*m, in.go);
    maps::PoseMaps maps = maps::compute_pose_maps(*m, poses, in.parts, in.base, 5);
    benchmark::DoNotOptimize(maps.b[0].data());
  }
  state.counters["cells/s"] = benchmark::Counter(static_cast<double>(grid) * grid, benchmark::Counter::kIsIterationInvariantRate);
}

// The two stages of run() apart: the grid's poses (GP prediction, decoding,
// FK) and the five maps from them (eq. (9) on the cells and the captured
// poses, the levels).
void stages(benchmark::State& state, bool grid_stage, const model::PoseModel* m) {
  if (!m) {
    state.SkipWithError("shared mocap folder absent");
    return;
  }
  const MapsInputs in = maps_inputs(*m, 100, false, 0);
  maps::GridPoses poses = maps::compute_grid_poses(*m, in.go);
  for (auto _ : state) {
    if (grid_stage) {
      poses = maps::compute_grid_poses(*m, in.go);
      benchmark::DoNotOptimize(poses.positions.data());
    } else {
      maps::PoseMaps maps = maps::compute_pose_maps(*m, poses, in.parts, in.base, 5);
      benchmark::DoNotOptimize(maps.b[0].data());
    }
  }
}

void height(benchmark::State& state, int grid) {
  const model::PoseModel* m = model();
  if (!m) {
    state.SkipWithError("shared mocap folder absent");
    return;
  }
  for (auto _ : state) {
    maps::LatentField f = maps::compute_latent_field(*m, grid, 0.0);
    benchmark::DoNotOptimize(f.height.data());
  }
}

void BM_FiveMaps_100(benchmark::State& s) { run(s, 100, false, 0); }
void BM_FiveMaps_100_Sparse100k(benchmark::State& s) { run(s, 100, false, 0, sparse_model()); }
void BM_FiveMapsAndHeight_100_Sparse100k(benchmark::State& s) { run(s, 100, true, 0, sparse_model()); }
void BM_GridPoses_100_Sparse100k(benchmark::State& s) { stages(s, true, sparse_model()); }
void BM_PoseMapsFromGrid_100_Sparse100k(benchmark::State& s) { stages(s, false, sparse_model()); }
void BM_DefaultMaps_100(benchmark::State& s) { spec_maps(s, model(), 100); }
void BM_DefaultMaps_100_Sparse100k(benchmark::State& s) { spec_maps(s, sparse_model(), 100); }
void BM_FiveMaps_100_1thread(benchmark::State& s) { run(s, 100, false, 1); }
void BM_FiveMapsAndHeight_100(benchmark::State& s) { run(s, 100, true, 0); }
void BM_FiveMaps_512(benchmark::State& s) { run(s, 512, false, 0); }
void BM_FiveMapsAndHeight_512(benchmark::State& s) { run(s, 512, true, 0); }
void BM_Height_100(benchmark::State& s) { height(s, 100); }
void BM_Height_512(benchmark::State& s) { height(s, 512); }

}  // namespace

BENCHMARK(BM_FiveMaps_100)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMaps_100_Sparse100k)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMapsAndHeight_100_Sparse100k)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_GridPoses_100_Sparse100k)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_PoseMapsFromGrid_100_Sparse100k)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_DefaultMaps_100)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_DefaultMaps_100_Sparse100k)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMaps_100_1thread)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMapsAndHeight_100)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Height_100)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMaps_512)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMapsAndHeight_512)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Height_512)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime()->UseRealTime();

namespace {
// The machine's state beside the figures: a 959² GEMM on two threads (76
// GFLOP/s on a quiet machine of this kind; far less when the host steals
// time, and every figure above is then slower by about as much).
void BM_Reference_Gemm959_2threads(benchmark::State& state) {
  gp::linalg::set_threads(2);
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(959, 959), C;
  for (auto _ : state) gp::linalg::gemm(A, A, C);
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * 959 * 959 * 959, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Reference_Gemm959_2threads)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  benchmark::AddCustomContext("OpenBLAS kernels", gp::linalg::blas_core());
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
