// GP layer benchmark: posemap's GPLVM training beside the peers' recorded
// figures (../shared/bench/README.md) on the same matrices, with the same
// kernel, start (PCA, α = 1, γ = 1, β⁻¹ = e⁻²), objective E (plain GPLVM
// with a unit Gaussian prior on X) and 1000 iterations.
//
//   bench_gp                 the table (paper114 + medium959), then the
//                            Google Benchmark timings of one evaluation
//   bench_gp --quick         paper114 only in the table
//   bench_gp --no-table      only the Google Benchmark timings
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

#include "gp/linalg.h"
#include "gp/sgplvm.h"

namespace {

using namespace posemap::gp;

std::filesystem::path data_dir() {
  if (const char* env = std::getenv("POSEMAP_BENCH_DIR")) return env;
  return POSEMAP_BENCH_DATA_DIR;
}

Eigen::MatrixXd read_matrix(const std::string& name) {
  std::ifstream in(data_dir() / (name + ".txt"));
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::vector<double> row;
    double v;
    while (ls >> v) row.push_back(v);
    if (!row.empty()) rows.push_back(std::move(row));
  }
  Eigen::MatrixXd m;
  if (rows.empty()) return m;
  m.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows[0].size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < rows[0].size(); ++j)
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i].at(j);
  return m;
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
  for (int i = 0; i < argc; ++i) {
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
