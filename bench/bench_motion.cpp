// Motion-layer speed: BVH parse throughput (MB/s) on the largest shared clip
// and forward kinematics (frames/s) on a 31-joint CMU clip.  Skips, saying
// why, when the shared mocap folder is absent.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "motion/bvh.h"
#include "motion/fk.h"

namespace fs = std::filesystem;
using namespace posemap::motion;

namespace {

fs::path mocap_dir() {
  if (const char* env = std::getenv("POSEMAP_MOCAP_DIR")) return env;
  return POSEMAP_BENCH_MOCAP_DIR;
}

fs::path largest_bvh() {
  fs::path best;
  std::uintmax_t size = 0;
  if (!fs::is_directory(mocap_dir())) return best;
  for (const auto& e : fs::recursive_directory_iterator(mocap_dir()))
    if (e.path().extension() == ".bvh" && e.file_size() > size) {
      size = e.file_size();
      best = e.path();
    }
  return best;
}

void BM_ParseLargestBvh(benchmark::State& state) {
  fs::path path = largest_bvh();
  if (path.empty()) {
    state.SkipWithError("shared mocap folder absent");
    return;
  }
  std::string text = posemap::read_file(path);
  for (auto _ : state) {
    Clip clip = parse_bvh(text, path.string());
    benchmark::DoNotOptimize(clip.frames.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(text.size()));
  state.SetLabel(path.filename().string());
}
BENCHMARK(BM_ParseLargestBvh)->Unit(benchmark::kMillisecond);

void BM_ForwardKinematics31Joints(benchmark::State& state) {
  fs::path path = mocap_dir() / "cmu_mb/01_14.bvh";
  if (!fs::exists(path)) {
    state.SkipWithError("shared mocap folder absent");
    return;
  }
  Clip clip = read_bvh(path);
  WorldPose pose;
  int64_t frames = 0;
  for (auto _ : state) {
    for (int f = 0; f < clip.frame_count(); ++f) {
      forward_kinematics(clip.skeleton, clip.frames.row(f).data(), pose);
      benchmark::DoNotOptimize(pose.position.data());
    }
    frames += clip.frame_count();
  }
  state.SetItemsProcessed(frames);  // items/s = frames/s
  state.SetLabel("01_14.bvh, 31 joints + 7 End Sites");
}
BENCHMARK(BM_ForwardKinematics31Joints)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
