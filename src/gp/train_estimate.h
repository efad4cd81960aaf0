// Which GP to train (dense or sparse) and what training will cost, known
// before anything large is allocated: memory from N, D, M and the model kind,
// time from the flop count of one evaluation and this machine's measured
// GEMM rate.  `posemap train` and the studio print the estimate and refuse
// what would not fit in memory, naming the option that would.
#pragma once

#include <cstdint>
#include <string>

namespace posemap::gp {

enum class ModelKind { Auto, Dense, Sparse };
ModelKind parse_model_kind(const std::string& name);  // "auto", "dense", "sparse"; throws Error
const char* model_kind_name(ModelKind kind);

// Auto picks the sparse model above this many rows.  Measured with
// `bench_gp --sparse` (its crossover table, two threads): at M = 200 the
// sparse evaluation is cheaper than the dense one from N ≈ 700 up (0.042 s
// against 0.053 s there, 0.11 s against 2.2 s at N = 3,000); up to 3,000
// rows the dense model is kept since it is exact and still trains in
// minutes (the studio's old cap).
inline constexpr int kSparseAboveRows = 3000;
inline constexpr int kDefaultInducing = 200;

struct ModelChoice {
  ModelKind kind = ModelKind::Dense;
  int inducing = kDefaultInducing;  // M for the sparse model (capped at N)
};
// Dense or Sparse (never Auto) for N rows.
ModelKind resolve_model_kind(const ModelChoice& choice, long long rows);

struct TrainEstimate {
  ModelKind kind = ModelKind::Dense;
  long long rows = 0;
  int features = 0;
  int inducing = 0;
  double bytes = 0;            // peak memory of the GP while training
  double flops = 0;            // one objective-and-gradient evaluation
  double seconds_per_evaluation = 0;
  double seconds = 0;          // for `iterations` iterations (≈ 1.5 evaluations each)
  double gflops_rate = 0;      // the measured rate used
};

// `threads`: the threads training will use (0: this machine's, at most 2).
TrainEstimate estimate_training(ModelKind kind, long long rows, int features, int latent_dim, int inducing,
                                int iterations, int threads = 0);
// One line: "dense GP, 959 rows × 76: about 0.3 GiB, 0.12 s per evaluation, 3 min for 1000 iterations".
std::string describe(const TrainEstimate& e);

// The memory this process may still use: MemAvailable of /proc/meminfo (or
// the cgroup limit, whichever is lower); 0 when unknown.
std::uint64_t available_memory_bytes();

// Throws Error when `e` would not fit in `available` bytes (0: unknown, no
// check), naming the figure and the option that would fit (the sparse model,
// fewer inducing inputs, or --every K).
void check_fits(const TrainEstimate& e, std::uint64_t available, int latent_dim);

// The GEMM rate of this machine now (GFLOP/s, `threads` OpenBLAS threads),
// from a few milliseconds of work; cached after the first call.
double measured_gflops(int threads);

}  // namespace posemap::gp
