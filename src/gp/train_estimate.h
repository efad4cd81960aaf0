// Which GP to train (dense or sparse) and what training will cost, known
// before anything large is allocated: memory from N, D, M and the model kind,
// time from the flop count of one evaluation and this machine's measured
// GEMM rate.  `posemap train` and the studio print the estimate and refuse
// what would not fit in memory, naming the option that would.
#pragma once

#include <cstdint>
#include <string>

#include "gp/model_kind.h"

namespace posemap::gp {


// Auto picks the sparse model above this many rows, unless the run asks
// for a term only the dense model has (dynamics, back-constraints).
// Measured on the shared clips at full rate, dense and sparse on the same
// rows (`bench_heldout --sparse --same-rows`, held-out joint error, docs/
// method.md §3.2): at 771 and 838 rows the sparse model (M = 200)
// reconstructs as well as the dense one or better and trains 6-7 × faster
// (13-38 s against 85-251 s); at 1,330 rows it is 1 % worse and 25 × faster
// (23 s against 566 s); at 1,636 rows better and 52 × faster (20 s against
// 1,047 s).  The evaluation itself is cheaper from N ≈ 700
// (`bench_gp --sparse`'s crossover table).  Up to 1,000 rows the exact
// model is kept: it trains in a few minutes.
inline constexpr int kSparseAboveRows = 1000;
inline constexpr int kDefaultInducing = 200;

struct ModelChoice {
  ModelKind kind = ModelKind::Dense;
  int inducing = kDefaultInducing;  // M for the sparse model (capped at N)
};
// Dense or Sparse (never Auto) for N rows; `dense_terms`: the run asks for
// dynamics, which only the dense model has, so Auto
// keeps it dense at any size (the memory check still applies).
ModelKind resolve_model_kind(const ModelChoice& choice, long long rows, bool dense_terms = false);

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

// `threads`: the threads training will use (0: this machine's, at most 2);
// `back_constraints`: their kernel is counted too (N × N dense, N × M sparse).
TrainEstimate estimate_training(ModelKind kind, long long rows, int features, int latent_dim, int inducing,
                                int iterations, int threads = 0, bool back_constraints = false);
// One line: "dense GP, 959 rows × 76: about 0.3 GiB, 0.12 s per evaluation, 3 min for 1000 iterations".
std::string describe(const TrainEstimate& e);
// Its time alone: "3 min for 1000 iterations" as describe says it ("3 min").
std::string describe_time(const TrainEstimate& e);

// The memory this process may still use, the lowest of: MemAvailable of
// /proc/meminfo; what is left below its cgroup's limit (v2: memory.max less
// memory.current of the process's own cgroup, from /proc/self/cgroup; v1:
// memory.limit_in_bytes less memory.usage_in_bytes); what is left of its
// address space under RLIMIT_AS (ulimit -v) beyond its VmSize.  0 when none
// is known.
std::uint64_t available_memory_bytes();
// The same with the files read under `root` ("/" in use: proc/meminfo,
// proc/self/cgroup, sys/fs/cgroup/...) and RLIMIT_AS given (0: unlimited)
// with the address space in use: for tests.
std::uint64_t available_memory_bytes(const std::string& root, std::uint64_t address_limit,
                                     std::uint64_t address_used);

// What a refusal may advise: --every K (not for --matrix) and the sparse
// model (not with --dynamics, which only the dense model has).
struct FitAdvice {
  bool every = true;
  bool sparse = true;
};

// Throws Error when `e` would not fit in `available` bytes (0: unknown, no
// check), naming the figure and the option that would fit (the sparse model,
// fewer inducing inputs, or --every K, as `advice` allows).
void check_fits(const TrainEstimate& e, std::uint64_t available, int latent_dim, FitAdvice advice = {});

// Peak bytes of loading a model file of N rows, D features and q latent
// dimensions (M inducing inputs for the sparse model; 0: dense): the parsed
// JSON, the data and the GP's N × N (dense) or N × M (sparse) matrices.
double model_load_bytes(bool sparse, double rows, double features, double latent_dim, double inducing);
// Throws Error when loading such a model would not fit in `available` bytes
// (0: unknown, no check), naming the figure.
void check_model_fits(bool sparse, long long rows, long long features, long long latent_dim, long long inducing,
                      std::uint64_t available);

// The GEMM rate of this machine now (GFLOP/s, `threads` OpenBLAS threads),
// from a few milliseconds of work; cached after the first call.
double measured_gflops(int threads);

}  // namespace posemap::gp
