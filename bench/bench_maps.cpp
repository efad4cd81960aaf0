// Pose-map speed (issue 4): all five maps from a trained model of ~1000 frames
// (CMU 131_01, 994 frames, 3dsMax rig) at 100×100 (target < 50 ms) and
// 512×512 (target < 1 s).  "maps" = batched prediction of f(x) + FK of every
// grid point + eqs. (9)-(10); the variants with h(x) add the σ²(x) the query
// and the latent picture need; "Height" is h(x) alone (compute_latent_field).
// Times are wall clock; the CPU column is the whole process's (all threads).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include "model/pose_model.h"
#include "gp/sgplvm.h"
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

void run(benchmark::State& state, int grid, bool heights, int threads) {
  const model::PoseModel* m = model();
  if (!m) {
    state.SkipWithError("shared mocap folder absent");
    return;
  }
  maps::Parts parts = maps::assign_parts(m->skeleton());
  maps::BasePose base = maps::resolve_base_pose(*m, "frame:131_01:100");
  maps::GridPoseOptions go;
  go.grid = grid;
  go.with_height = heights;
  go.threads = threads;
  for (auto _ : state) {
    maps::GridPoses poses = maps::compute_grid_poses(*m, go);
    maps::PoseMaps maps = maps::compute_pose_maps(*m, poses, parts, base, 5);
    benchmark::DoNotOptimize(maps.b[0].data());
  }
  state.counters["cells/s"] = benchmark::Counter(static_cast<double>(grid) * grid, benchmark::Counter::kIsIterationInvariantRate);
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
void BM_FiveMaps_100_1thread(benchmark::State& s) { run(s, 100, false, 1); }
void BM_FiveMapsAndHeight_100(benchmark::State& s) { run(s, 100, true, 0); }
void BM_FiveMaps_512(benchmark::State& s) { run(s, 512, false, 0); }
void BM_FiveMapsAndHeight_512(benchmark::State& s) { run(s, 512, true, 0); }
void BM_Height_100(benchmark::State& s) { height(s, 100); }
void BM_Height_512(benchmark::State& s) { height(s, 512); }

}  // namespace

BENCHMARK(BM_FiveMaps_100)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMaps_100_1thread)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMapsAndHeight_100)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Height_100)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMaps_512)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_FiveMapsAndHeight_512)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Height_512)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK_MAIN();
