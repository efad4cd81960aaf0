// Model files at library scale: save and load time, and file size, of a
// sparse model of N rows × 76 features (M = 200) in the JSON form and the
// binary one (docs/model-format.md, "Binary").  The model is initialised,
// not trained (its arrays are what the files hold either way).  Counters:
// bytes of the file and of its raw arrays.
//   build/bench/bench_model_io --benchmark_filter='Load'
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "gp/sparse_sgplvm.h"
#include "model/pose_model.h"

namespace fs = std::filesystem;
using namespace posemap;

namespace {

// One model per size, saved once in both forms.
struct Files {
  fs::path json, npz;
  double raw_bytes = 0;
};

const Files& files(long long rows) {
  static std::map<long long, Files> cache;
  auto it = cache.find(rows);
  if (it != cache.end()) return it->second;
  const int D = 76;
  Eigen::MatrixXd Y = Eigen::MatrixXd::Random(rows, D);
  for (Eigen::Index i = 0; i < rows; ++i) Y.row(i) += std::sin(0.01 * static_cast<double>(i)) * Eigen::RowVectorXd::Ones(D);
  gp::SgplvmOptions o;
  gp::SparseOptions so;
  so.inducing = 200;
  motion::Segment seg;
  seg.name = "bench";
  seg.rows = static_cast<int>(rows);
  const model::PoseModel m = model::PoseModel::matrix_model(
      {seg}, std::make_shared<const gp::SparseSgplvm>(gp::SparseSgplvm::initialise(Y, o, so)));
  const fs::path dir = fs::temp_directory_path() / ("posemap_bench_io_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  Files f{dir / (std::to_string(rows) + ".json"), dir / (std::to_string(rows) + ".npz"),
          8.0 * static_cast<double>(rows) * (D + 2)};
  m.save(f.json);
  m.save(f.npz);
  return cache.emplace(rows, f).first->second;
}

void load(benchmark::State& state, bool binary) {
  const Files& f = files(state.range(0));
  const fs::path& p = binary ? f.npz : f.json;
  for (auto _ : state) {
    model::PoseModel m = model::PoseModel::load(p);
    benchmark::DoNotOptimize(m.latent().data());
  }
  state.counters["file_bytes"] = static_cast<double>(fs::file_size(p));
  state.counters["file_per_raw"] = static_cast<double>(fs::file_size(p)) / f.raw_bytes;
}

void BM_LoadJson(benchmark::State& state) { load(state, false); }
void BM_LoadBinary(benchmark::State& state) { load(state, true); }
BENCHMARK(BM_LoadJson)->Arg(10'000)->Arg(100'000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_LoadBinary)->Arg(10'000)->Arg(100'000)->Arg(1'000'000)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
