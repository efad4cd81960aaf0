#include "gp/train_estimate.h"

#include <fmt/format.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <sys/resource.h>

#include "base/error.h"
#include "gp/linalg.h"

namespace posemap::gp {

ModelKind parse_model_kind(const std::string& name) {
  if (name == "auto") return ModelKind::Auto;
  if (name == "dense") return ModelKind::Dense;
  if (name == "sparse") return ModelKind::Sparse;
  fail("unknown model '{}' (expected dense, sparse or auto)", name);
}

const char* model_kind_name(ModelKind kind) {
  switch (kind) {
    case ModelKind::Dense: return "dense";
    case ModelKind::Sparse: return "sparse";
    case ModelKind::Auto: break;
  }
  return "auto";
}

ModelKind resolve_model_kind(const ModelChoice& choice, long long rows, bool dense_terms) {
  if (choice.kind != ModelKind::Auto) return choice.kind;
  return rows > kSparseAboveRows && !dense_terms ? ModelKind::Sparse : ModelKind::Dense;
}

namespace {

int training_threads(int threads) {
  if (threads > 0) return threads;
  return static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 2u));
}

// Peak bytes while training, counted from the code: the dense objective holds
// four N × N matrices (distances, K_f, L, G) and the model two (K⁻¹, L), and
// the model's refresh at the end builds three more before the old ones go;
// the sparse objective holds K_uf (M × N) and per-chunk M × M and M × D
// partial sums.  Both keep a few N × D copies of the data (clips, encoded
// features, centred, modelled columns) and the optimiser's vectors.
double bytes_for(ModelKind kind, double N, double D, double q, double M) {
  const double common = 8.0 * (6.0 * N * D + 12.0 * N * q) + 64e6;  // + the program itself
  if (kind == ModelKind::Dense) return common + 8.0 * (9.0 * N * N + 4.0 * N * D);
  return common + 8.0 * (N * M + 64.0 * (M * M + M * D) + 30.0 * M * M + 2.0 * 2048.0 * M);
}

double flops_for(ModelKind kind, double N, double D, double M) {
  if (kind == ModelKind::Dense) return N * N * N + 3.0 * N * N * D + 30.0 * N * N;
  // 3NM² + 4NMD in BLAS; the kernel's exp and the gradient's elementwise
  // work ≈ 40 flops per (i, m); O(M³) between the passes.
  return 3.0 * N * M * M + 4.0 * N * M * D + 40.0 * N * M + 12.0 * M * M * M;
}

std::uint64_t read_u64(const std::string& path) {
  std::ifstream in(path);
  std::string s;
  if (!(in >> s) || s == "max") return 0;
  try {
    return std::stoull(s);
  } catch (...) {
    return 0;
  }
}

}  // namespace

double measured_gflops(int threads) {
  static std::mutex m;
  static int cached_threads = -1;
  static double cached = 0;
  std::lock_guard lock(m);
  if (cached_threads == threads && cached > 0) return cached;
  const int saved = linalg::threads();
  linalg::set_threads(threads);
  const int n = 320;
  Eigen::MatrixXd A = Eigen::MatrixXd::Constant(n, n, 0.5), B = Eigen::MatrixXd::Constant(n, n, 0.25), C;
  linalg::gemm(A, B, C);  // warm up
  double best = 1e30;
  for (int r = 0; r < 3; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    linalg::gemm(A, B, C);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  linalg::set_threads(saved);
  cached = 2.0 * n * n * n / std::max(best, 1e-6) / 1e9;
  cached_threads = threads;
  return cached;
}

TrainEstimate estimate_training(ModelKind kind, long long rows, int features, int latent_dim, int inducing,
                                int iterations, int threads, bool back_constraints) {
  if (kind == ModelKind::Auto) kind = resolve_model_kind({kind, inducing}, rows);
  TrainEstimate e;
  e.kind = kind;
  e.rows = rows;
  e.features = features;
  e.inducing = kind == ModelKind::Sparse ? static_cast<int>(std::min<long long>(inducing, rows)) : 0;
  const double N = static_cast<double>(rows), D = features, q = latent_dim, M = e.inducing;
  e.bytes = bytes_for(kind, N, D, q, M);
  // Back-constraints (gp/back_constraint.cpp): the kernel kept while training
  // and, at the start, its distances and the weights' solve beside it.
  if (back_constraints) e.bytes += kind == ModelKind::Dense ? 8.0 * 3.0 * N * N : 8.0 * (3.0 * N * M + N * D);
  e.flops = flops_for(kind, N, D, M);
  const int t = training_threads(threads);
  e.gflops_rate = measured_gflops(t);
  // Measured on this code: the objective runs at about 60% of the GEMM rate
  // (dense: Cholesky and inverse; sparse: SYRK/GEMM on chunks plus the
  // elementwise passes); SCG takes about 1.5 evaluations per iteration.
  e.seconds_per_evaluation = e.flops / (0.6 * e.gflops_rate * 1e9);
  e.seconds = e.seconds_per_evaluation * 1.5 * iterations;
  return e;
}

namespace {
std::string human_bytes(double b) {
  if (b >= 1024.0 * 1024 * 1024) return fmt::format("{:.1f} GiB", b / (1024.0 * 1024 * 1024));
  return fmt::format("{:.0f} MiB", b / (1024.0 * 1024));
}
std::string human_seconds(double s) {
  if (s < 120) return fmt::format("{:.0f} s", std::max(1.0, s));
  if (s < 7200) return fmt::format("{:.0f} min", s / 60);
  return fmt::format("{:.1f} h", s / 3600);
}
}  // namespace

std::string describe_time(const TrainEstimate& e) { return human_seconds(e.seconds); }

std::string describe(const TrainEstimate& e) {
  std::string model = e.kind == ModelKind::Sparse ? fmt::format("sparse GP (M = {})", e.inducing) : "dense GP";
  return fmt::format("{}, {} rows × {} features: about {} of memory, {:.3g} s per evaluation, {} in all",
                     model, e.rows, e.features, human_bytes(e.bytes), e.seconds_per_evaluation,
                     human_seconds(e.seconds));
}

namespace {

// A "key: N kB" line's bytes in a /proc file (0: absent).
std::uint64_t proc_kb(const std::string& path, const std::string& key) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) != 0) continue;
    std::istringstream ls(line.substr(key.size()));
    std::uint64_t kb = 0;
    if (ls >> kb) return kb * 1024;
  }
  return 0;
}

std::uint64_t left_below(std::uint64_t limit, std::uint64_t used) { return limit > used ? limit - used : 1; }

// What is left under the process's own cgroup limit (0: none known).  v2
// names the group as "0::/PATH" in /proc/self/cgroup; v1 as
// "N:memory:/PATH" (or "N:...,memory,...:/PATH").  Inside a container the
// group is often the mount's root, so that is tried too.
std::uint64_t cgroup_left(const std::string& root) {
  std::ifstream in(root + "proc/self/cgroup");
  std::string line, v2, v1;
  while (std::getline(in, line)) {
    const auto a = line.find(':'), b = line.find(':', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string controllers = "," + line.substr(a + 1, b - a - 1) + ",";
    if (line.compare(0, a, "0") == 0 && b == a + 1) v2 = line.substr(b + 1);
    if (controllers.find(",memory,") != std::string::npos) v1 = line.substr(b + 1);
  }
  std::uint64_t best = 0;
  auto take = [&](std::uint64_t limit, std::uint64_t used) {
    if (limit == 0 || limit >= (std::uint64_t{1} << 60)) return;  // "max", or v1's "no limit" figure
    const std::uint64_t left = left_below(limit, used);
    if (best == 0 || left < best) best = left;
  };
  // A missing file reads as 0 and is passed over.
  for (const std::string& g : {v2, std::string()}) {
    const std::string d = root + "sys/fs/cgroup" + (g == "/" ? "" : g);
    take(read_u64(d + "/memory.max"), read_u64(d + "/memory.current"));
  }
  for (const std::string& g : {v1, std::string()}) {
    const std::string d = root + "sys/fs/cgroup/memory" + (g == "/" ? "" : g);
    take(read_u64(d + "/memory.limit_in_bytes"), read_u64(d + "/memory.usage_in_bytes"));
  }
  return best;
}

}  // namespace

std::uint64_t available_memory_bytes(const std::string& root, std::uint64_t address_limit,
                                     std::uint64_t address_used) {
  std::uint64_t avail = proc_kb(root + "proc/meminfo", "MemAvailable:");
  auto lower = [&](std::uint64_t left) {
    if (left > 0 && (avail == 0 || left < avail)) avail = left;
  };
  lower(cgroup_left(root));
  if (address_limit > 0) lower(left_below(address_limit, address_used));
  return avail;
}

std::uint64_t available_memory_bytes() {
  struct rlimit rl{};
  std::uint64_t limit = 0;
  if (::getrlimit(RLIMIT_AS, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) limit = rl.rlim_cur;
  return available_memory_bytes("/", limit, limit > 0 ? proc_kb("/proc/self/status", "VmSize:") : 0);
}

void check_fits(const TrainEstimate& e, std::uint64_t available, int latent_dim, FitAdvice advice) {
  if (available == 0 || e.bytes <= 0.9 * static_cast<double>(available)) return;
  const double avail = static_cast<double>(available);
  // The smallest --every K whose rows fit with the same model.
  long long every = 2;
  while (every < e.rows &&
         bytes_for(e.kind, std::ceil(static_cast<double>(e.rows) / every), e.features, latent_dim,
                   std::min<double>(e.inducing, std::ceil(static_cast<double>(e.rows) / every))) > 0.9 * avail)
    ++every;
  const std::string fewer = advice.every ? fmt::format("keep fewer frames (--every {} fits)", every)
                                         : fmt::format("give fewer rows (about 1 in {} fits)", every);
  if (e.kind == ModelKind::Dense) {
    double sparse = bytes_for(ModelKind::Sparse, static_cast<double>(e.rows), e.features, latent_dim,
                              std::min<double>(kDefaultInducing, static_cast<double>(e.rows)));
    if (!advice.sparse)
      fail("a dense GP on {} rows needs about {} (N × N matrices), more than the {} this process has available "
           "(memory, its cgroup or ulimit -v); the dynamics need the dense model, so {}, or drop --dynamics and "
           "train the sparse model",
           e.rows, human_bytes(e.bytes), human_bytes(avail), fewer);
    fail("a dense GP on {} rows needs about {} (N × N matrices), more than the {} this process has available "
         "(memory, its cgroup or ulimit -v); train the sparse model instead (--model sparse, about {} at "
         "--inducing {}), or {}",
         e.rows, human_bytes(e.bytes), human_bytes(avail), human_bytes(sparse), kDefaultInducing, fewer);
  }
  fail("a sparse GP on {} rows with {} inducing inputs needs about {}, more than the {} this process has "
       "available (memory, its cgroup or ulimit -v); {} or use fewer inducing inputs (--inducing)",
       e.rows, e.inducing, human_bytes(e.bytes), human_bytes(avail), fewer);
}

double model_load_bytes(bool sparse, double N, double D, double q, double M) {
  // The data and latent points, the mean and scales, and what the GP builds
  // on load: dense, K, its Cholesky factor and inverse and their temporaries
  // (five N × N); sparse, K_uf by chunks and a few M × M and M × D.
  const double common = 8.0 * (3.0 * N * D + 3.0 * N * q) + 64e6;
  if (!sparse) return common + 8.0 * 5.0 * N * N;
  return common + 8.0 * (2048.0 * M + 8.0 * M * M + 4.0 * M * D);
}

void check_model_fits(bool sparse, long long rows, long long features, long long latent_dim, long long inducing,
                      std::uint64_t available) {
  const double bytes = model_load_bytes(sparse, static_cast<double>(rows), static_cast<double>(features),
                                        static_cast<double>(latent_dim), static_cast<double>(inducing));
  if (available == 0 || bytes <= 0.9 * static_cast<double>(available)) return;
  fail("gp: a {} model of {} rows × {} features needs about {} to load{}, more than the {} this process has "
       "available (memory, its cgroup or ulimit -v)",
       sparse ? "sparse" : "dense", rows, features, human_bytes(bytes), sparse ? "" : " (N × N matrices)",
       human_bytes(static_cast<double>(available)));
}

}  // namespace posemap::gp
