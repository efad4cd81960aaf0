// GP layer benchmark: posemap's GPLVM training beside the peers' recorded
// figures (../shared/bench/README.md) on the same matrices, with the same
// kernel, start (PCA, α = 1, γ = 1, β⁻¹ = e⁻²), objective E (plain GPLVM
// with a unit Gaussian prior on X) and 1000 iterations.
//
//   bench_gp                 the table (paper114 + medium959), then the
//                            Google Benchmark timings of one evaluation
//   bench_gp --quick         paper114 only in the table
//   bench_gp --no-table      only the Google Benchmark timings
//   bench_gp --sparse        the sparse model (gp/sparse_sgplvm.h) beside GPy's
//                            SparseGPLVM on large3459 and the 20,000-row tiled
//                            matrix: CPU and wall seconds per evaluation,
//                            GFLOP/s against 3NM² + 4NMD; the dense/sparse
//                            crossover; peak memory
//   bench_gp --sparse-eval N [M]
//                            one evaluation of the sparse model on the N-row
//                            tiled matrix (M = 200 unless given)
//   bench_gp --sparse-train N [ITERATIONS [scg|lbfgs]]
//                            1000 (or ITERATIONS) SCG (or L-BFGS, GPy's
//                            optimiser) iterations of the sparse model,
//                            M = 200, two threads, on the N-row tiled
//                            matrix: wall time, evaluations, peak memory
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <ctime>
#include <random>

#include "gp/grid_predict.h"
#include "gp/linalg.h"
#include "gp/sgplvm.h"
#include "gp/sparse_sgplvm.h"

#include "bench_matrices.h"

namespace {

using namespace posemap::gp;

std::filesystem::path data_dir() {
  if (const char* env = std::getenv("POSEMAP_BENCH_DIR")) return env;
  return POSEMAP_BENCH_DATA_DIR;
}

Eigen::MatrixXd read_matrix(const std::string& name) {
  return posemap::bench::read_matrix_file(data_dir() / (name + ".txt"));
}

SgplvmOptions peer_start() {
  SgplvmOptions o;
  o.plain = true;  // E of the README: no scales, no priors on α, β, γ
  return o;
}

// Flops of one objective-and-gradient evaluation: Cholesky N³/3, inverse
// 2N³/3, K⁻¹Y 2N²D, AAᵀ N²D (the O(N²q) rest is not counted).
double eval_flops(double n, double d) { return n * n * n + 3.0 * n * n * d; }

double seconds_per_eval(SgplvmObjective& f, const Eigen::VectorXd& p, int reps) {
  Eigen::VectorXd g;
  f.evaluate(p, &g);  // warm up
  auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < reps; ++i) benchmark::DoNotOptimize(f.evaluate(p, &g));
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
}

struct PeerRow {
  const char* what;
  const char* iterations;
  double seconds;
  const char* per;
  double E;
};

void table_for(const std::string& name, const std::vector<PeerRow>& peers, int threads) {
  Eigen::MatrixXd Y = read_matrix(name);
  if (Y.size() == 0) {
    fmt::print("{}: {} absent, skipped\n", name, (data_dir() / (name + ".txt")).string());
    return;
  }
  const double N = static_cast<double>(Y.rows()), D = static_cast<double>(Y.cols());
  linalg::set_threads(threads);
  Sgplvm start = Sgplvm::initialise(Y, peer_start());
  SgplvmObjective f(start.centred_data(), 2, true, ScaleMode::Joint);
  double t_eval = seconds_per_eval(f, start.parameters(), N < 500 ? 2000 : 20);
  fmt::print("\n{} ({} × {}), {} OpenBLAS thread(s); E at the PCA start {:.1f}\n", name, Y.rows(),
             Y.cols(), threads, f.evaluate(start.parameters(), nullptr));
  fmt::print("  one objective+gradient evaluation: {:.3f} ms", t_eval * 1e3);
  if (N >= 500) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(Y.rows(), Y.rows()), C;
    linalg::gemm(A, A, C);
    auto t0 = std::chrono::steady_clock::now();
    const int reps = 5;
    for (int i = 0; i < reps; ++i) linalg::gemm(A, A, C);
    double t_gemm = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
    fmt::print(", {:.1f} GFLOP/s (N³ + 3N²D flops); a plain {}×{} GEMM: {:.1f} GFLOP/s",
               eval_flops(N, D) / t_eval * 1e-9, Y.rows(), Y.rows(), 2 * N * N * N / t_gemm * 1e-9);
  }
  fmt::print("\n");
  fmt::print("  {:<28} {:>12} {:>9} {:>14} {:>12}\n", "implementation, optimiser", "iterations", "s",
             "s/iteration", "E reached");
  for (const PeerRow& p : peers)
    fmt::print("  {:<28} {:>12} {:>9.2f} {:>14} {:>12.1f}\n", p.what, p.iterations, p.seconds, p.per, p.E);
  for (OptimizerKind kind : {OptimizerKind::Scg, OptimizerKind::Lbfgs}) {
    Sgplvm m = Sgplvm::initialise(Y, peer_start());
    TrainOptions t;
    t.optimizer = kind;
    t.threads = threads;
    t.optimizer_options.max_iterations = 1000;
    TrainReport r = m.train(t);
    std::string its = fmt::format("{} ({} ev)", r.iterations, r.evaluations);
    std::string per = fmt::format("{:.4f}", r.seconds / std::max(1, r.iterations));
    fmt::print("  {:<28} {:>12} {:>9.2f} {:>14} {:>12.1f}\n",
               kind == OptimizerKind::Scg ? "posemap, SCG" : "posemap, L-BFGS", its, r.seconds, per,
               r.peer_objective);
  }
}

void print_table(bool quick) {
  fmt::print("posemap GPLVM beside the peers' recorded figures (../shared/bench/README.md).\n"
             "Peers' cost of one objective+gradient evaluation: GPy about 1.5 ms at paper114 and 81 ms\n"
             "at medium959 (two threads); GPy's SCG makes about 3 evaluations per iteration.\n");
  table_for("paper114",
            {{"GPy 1.14.2, SCG", "1000", 4.42, "0.0044", -11376.8},
             {"GPy, L-BFGS-B", "1002 fe", 1.78, "0.0018 / fe", -11426.2},
             {"GPc (C++), SCG", "785", 11.1, "0.0142", -11290.9}},
            1);
  if (quick) return;
  table_for("medium959",
            {{"GPy, SCG, t2", "1000", 242, "0.242", -190380.7},
             {"GPy, L-BFGS-B, t2", "1001 fe", 91.3, "0.091 / fe", -187775.4},
             {"GPc, SCG", "383", 526, "1.37", -185259.2}},
            2);
}

// ---- the sparse model ------------------------------------------------------

using posemap::bench::tiled;

double peak_mib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0;
}

double sparse_flops(double N, double M, double D) { return 3 * N * M * M + 4 * N * M * D; }

SparseSgplvm sparse_start(const Eigen::MatrixXd& Y, int M) {
  SgplvmOptions o;  // the method's scaled model (scales and priors), PCA start
  o.warn = [](const std::string&) {};
  SparseOptions so;
  so.inducing = M;
  return SparseSgplvm::initialise(Y, o, so);
}

// CPU and wall seconds of one objective-and-gradient evaluation.
std::pair<double, double> time_sparse(SparseSgplvmObjective& f, const Eigen::VectorXd& p, int reps) {
  Eigen::VectorXd g;
  f.evaluate(p, &g);
  std::clock_t c0 = std::clock();
  auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < reps; ++i) benchmark::DoNotOptimize(f.evaluate(p, &g));
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
  double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC / reps;
  return {cpu, wall};
}

void sparse_row(const std::string& label, const Eigen::MatrixXd& Y, int M, const char* peer) {
  SparseSgplvm m = sparse_start(Y, M);
  const double N = static_cast<double>(Y.rows()), D = static_cast<double>(m.modelled_features());
  const Eigen::VectorXd p = m.parameters();
  SparseSgplvmObjective f = m.objective_function(1, [](const std::string&) {});
  int reps = N > 10000 ? 5 : 15;
  auto [cpu1, wall1] = time_sparse(f, p, reps);
  f.set_threads(2);
  auto [cpu2, wall2] = time_sparse(f, p, reps);
  fmt::print("  {:<12} {:>6} {:>4} {:>12.4f} {:>10.1f} {:>12.4f} {:>10.1f} {:>14}\n", label, Y.rows(), M, cpu1,
             sparse_flops(N, M, D) / cpu1 * 1e-9, wall2, sparse_flops(N, M, D) / wall2 * 1e-9, peer);
}

void print_sparse() {
  Eigen::MatrixXd large = read_matrix("large3459");
  if (large.size() == 0) {
    fmt::print("large3459 absent in {}: skipped\n", data_dir().string());
    return;
  }
  const double gemm1 = [] {
    linalg::set_threads(1);
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(800, 800), C;
    linalg::gemm(A, A, C);
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 3; ++i) linalg::gemm(A, A, C);
    return 3 * 2 * 800.0 * 800 * 800 / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() * 1e-9;
  }();
  fmt::print("\nSparse Scaled GPLVM (collapsed bound, scaled mode, PCA start, inducing inputs by k-means)\n"
             "beside GPy 1.14.2 SparseGPLVM (CPU s per evaluation on one thread, ../shared/bench/README.md).\n"
             "GFLOP/s against the 3NM² + 4NMD flops of the BLAS part; one 800² GEMM on one thread: {:.1f} GFLOP/s.\n",
             gemm1);
  fmt::print("  {:<12} {:>6} {:>4} {:>12} {:>10} {:>12} {:>10} {:>14}\n", "matrix", "N", "M", "CPU s, 1 th",
             "GFLOP/s", "wall s, 2 th", "GFLOP/s", "GPy CPU s, 1 th");
  sparse_row("large3459", large, 100, "0.09-0.11");
  sparse_row("large3459", large, 200, "0.13-0.15");
  Eigen::MatrixXd t20 = tiled(large, 20000);
  sparse_row("tiled20000", t20, 100, "0.24-0.27");
  sparse_row("tiled20000", t20, 200, "0.45-0.51");
  fmt::print("  peak memory so far: {:.0f} MiB\n", peak_mib());

  // Where the sparse evaluation (M = 200) becomes cheaper than the dense one,
  // both on two threads, on the first N rows of the tiled matrix.
  fmt::print("\nDense vs sparse (M = 200) wall s per evaluation, two threads:\n  {:>6} {:>10} {:>10}\n", "N", "dense",
             "sparse");
  for (Eigen::Index N : {400, 700, 1000, 1500, 2000, 3000}) {
    Eigen::MatrixXd Y = t20.topRows(N);
    Y = Y.rowwise() - Y.colwise().mean();
    SgplvmOptions o;
    o.warn = [](const std::string&) {};
    Sgplvm d = Sgplvm::initialise(Y, o);
    linalg::set_threads(2);
    SgplvmObjective fd = d.objective_function([](const std::string&) {});
    double td = seconds_per_eval(fd, d.parameters(), N < 1500 ? 5 : 2);
    SparseSgplvm s = sparse_start(Y, 200);
    SparseSgplvmObjective fs = s.objective_function(2, [](const std::string&) {});
    double ts = time_sparse(fs, s.parameters(), 5).second;
    fmt::print("  {:>6} {:>10.4f} {:>10.4f}\n", N, td, ts);
  }
}

// One row of the table above for any N (large3459 tiled) and M.
void sparse_eval(Eigen::Index N, int M) {
  Eigen::MatrixXd large = read_matrix("large3459");
  if (large.size() == 0) {
    fmt::print("large3459 absent in {}: skipped\n", data_dir().string());
    return;
  }
  fmt::print("  {:<12} {:>6} {:>4} {:>12} {:>10} {:>12} {:>10} {:>14}\n", "matrix", "N", "M", "CPU s, 1 th",
             "GFLOP/s", "wall s, 2 th", "GFLOP/s", "GPy CPU s, 1 th");
  sparse_row(N == large.rows() ? "large3459" : fmt::format("tiled{}", N), N == large.rows() ? large : tiled(large, N),
             M, "-");
  fmt::print("  peak memory: {:.0f} MiB\n", peak_mib());
}

void sparse_train(Eigen::Index N, int iterations, bool lbfgs) {
  Eigen::MatrixXd large = read_matrix("large3459");
  if (large.size() == 0) {
    fmt::print("large3459 absent in {}: skipped\n", data_dir().string());
    return;
  }
  Eigen::MatrixXd Y = N == large.rows() ? Eigen::MatrixXd(large.rowwise() - large.colwise().mean()) : tiled(large, N);
  large.resize(0, 0);
  auto t0 = std::chrono::steady_clock::now();
  SparseSgplvm m = sparse_start(Y, 200);
  Y.resize(0, 0);
  double t_init = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  TrainOptions t;
  t.threads = 2;
  t.optimizer_options.max_iterations = iterations;
  t.optimizer = lbfgs ? OptimizerKind::Lbfgs : OptimizerKind::Scg;
  TrainReport r = m.train(t);
  fmt::print("sparse model, N = {}, M = 200, D = {}: start (PCA + k-means) {:.1f} s; {} {} iterations "
             "({} evaluations) in {:.1f} s ({:.3f} s per evaluation), objective {:.6g} from {:.6g}; "
             "peak memory {:.0f} MiB\n",
             N, m.modelled_features(), t_init, r.iterations, lbfgs ? "L-BFGS" : "SCG", r.evaluations, r.seconds,
             r.seconds / std::max(1, r.evaluations), r.objective, r.initial_objective, peak_mib());
  // The latent picture's f and σ² at 100 × 100 on this model (tiled grid
  // prediction, two threads).
  Eigen::VectorXd xs = Eigen::VectorXd::LinSpaced(100, m.latent().col(0).minCoeff(), m.latent().col(0).maxCoeff());
  Eigen::VectorXd ys = Eigen::VectorXd::LinSpaced(100, m.latent().col(1).minCoeff(), m.latent().col(1).maxCoeff());
  GridPredictOptions go;
  go.threads = 2;
  predict_grid(m, xs, ys, go);
  auto g0 = std::chrono::steady_clock::now();
  const int reps = 5;
  for (int i = 0; i < reps; ++i) predict_grid(m, xs, ys, go);
  fmt::print("  f(x) and σ²(x) on a 100 × 100 grid: {:.1f} ms\n",
             std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count() / reps * 1e3);
}

void BM_Evaluate(benchmark::State& state, const char* name) {
  static std::map<std::string, Eigen::MatrixXd> cache;
  if (!cache.count(name)) cache[name] = read_matrix(name);
  const Eigen::MatrixXd& Y = cache[name];
  if (Y.size() == 0) {
    state.SkipWithError("matrix absent");
    return;
  }
  linalg::set_threads(static_cast<int>(state.range(0)));
  Sgplvm start = Sgplvm::initialise(Y, peer_start());
  SgplvmObjective f(start.centred_data(), 2, true, ScaleMode::Joint);
  Eigen::VectorXd p = start.parameters(), g;
  for (auto _ : state) benchmark::DoNotOptimize(f.evaluate(p, &g));
  const double N = static_cast<double>(Y.rows()), D = static_cast<double>(Y.cols());
  state.counters["GFLOP/s"] = benchmark::Counter(eval_flops(N, D), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Gemm(benchmark::State& state) {
  linalg::set_threads(static_cast<int>(state.range(1)));
  const Eigen::Index n = state.range(0);
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n), C;
  for (auto _ : state) linalg::gemm(A, A, C);
  state.counters["GFLOP/s"] =
      benchmark::Counter(2.0 * static_cast<double>(n * n * n), benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK_CAPTURE(BM_Evaluate, paper114, "paper114")->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Evaluate, medium959, "medium959")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Gemm)->Args({959, 1})->Args({959, 2})->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, table = true;
  std::vector<char*> rest;
  fmt::print("OpenBLAS kernels: {} (OPENBLAS_CORETYPE, when set, decides)\n", linalg::blas_core());
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--sparse") == 0) {
      print_sparse();
      return 0;
    }
    if (std::strcmp(argv[i], "--sparse-eval") == 0 && i + 1 < argc) {
      sparse_eval(std::atol(argv[i + 1]), i + 2 < argc ? std::atoi(argv[i + 2]) : 200);
      return 0;
    }
    if (std::strcmp(argv[i], "--sparse-train") == 0 && i + 1 < argc) {
      sparse_train(std::atol(argv[i + 1]), i + 2 < argc ? std::atoi(argv[i + 2]) : 1000,
                   i + 3 < argc && std::strcmp(argv[i + 3], "lbfgs") == 0);
      return 0;
    }
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else if (std::strcmp(argv[i], "--no-table") == 0) {
      table = false;
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (table) print_table(quick);
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
