#include "gp/vector_kernels.h"

#include <algorithm>
#include <cmath>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace posemap::gp {
namespace {

constexpr double kLowest = -708.0, kHighest = 709.0;

// e^x = 2^k e^r with k = round(x / ln 2), r = x − k ln 2 (|r| ≤ ln2/2): ln 2
// in two parts (Cody–Waite; the high part has 32 significant bits, so k·hi
// is exact for |k| < 2^20) and e^r by its Taylor polynomial to r^13/13!
// (truncation below 2·10⁻¹⁶ on |r| ≤ 0.347).  2^k is built in the exponent
// bits; k is read from the low bits of x/ln 2 + 1.5·2^52.
constexpr double kLog2e = 1.4426950408889634074, kShift = 0x1.8p52;
constexpr double kLn2Hi = 0x1.62e42fee00000p-1, kLn2Lo = 0x1.a39ef35793c76p-33;
constexpr double kInvFact[14] = {1.0,
                                 1.0,
                                 1.0 / 2,
                                 1.0 / 6,
                                 1.0 / 24,
                                 1.0 / 120,
                                 1.0 / 720,
                                 1.0 / 5040,
                                 1.0 / 40320,
                                 1.0 / 362880,
                                 1.0 / 3628800,
                                 1.0 / 39916800,
                                 1.0 / 479001600,
                                 1.0 / 6227020800.0};

// weight_column's step on rows [m0, n), one at a time: hz is added to, the
// sum of v returned (the AVX2 kernel's tail and the plain version).
inline double weight_rows(const double* h, const double* k, const double* Z, std::ptrdiff_t ldz, int q,
                          const double* x, std::ptrdiff_t m0, std::ptrdiff_t n, double* rs, double* HX,
                          std::ptrdiff_t ldhx, double* hz) {
  double total = 0.0;
  for (std::ptrdiff_t m = m0; m < n; ++m) {
    const double v = h[m] * k[m];
    total += v;
    rs[m] += v;
    for (int c = 0; c < q; ++c) {
      hz[c] += v * Z[c * ldz + m];
      HX[c * ldhx + m] += x[c] * v;
    }
  }
  return total;
}

#if defined(__x86_64__)
#define POSEMAP_AVX2 __attribute__((target("avx2,fma")))

// alpha · e^{x0[u]} for U blocks of four exponents (0 below kLowest).  The
// blocks are interleaved: each one's polynomial is a chain of 13 dependent
// FMAs, and the pipeline only overlaps chains that sit close together.
template <int U>
POSEMAP_AVX2 inline void exp4(const __m256d* x0, __m256d va, __m256d* y) {
  const __m256d lo = _mm256_set1_pd(kLowest), hi = _mm256_set1_pd(kHighest);
  __m256d under[U], r[U], p[U];
  __m256i ki[U];
  for (int u = 0; u < U; ++u) {
    under[u] = _mm256_cmp_pd(x0[u], lo, _CMP_LT_OQ);
    const __m256d x = _mm256_min_pd(_mm256_max_pd(x0[u], lo), hi);
    __m256d kd = _mm256_fmadd_pd(x, _mm256_set1_pd(kLog2e), _mm256_set1_pd(kShift));
    ki[u] = _mm256_castpd_si256(kd);
    kd = _mm256_sub_pd(kd, _mm256_set1_pd(kShift));
    r[u] = _mm256_fnmadd_pd(kd, _mm256_set1_pd(kLn2Hi), x);
    r[u] = _mm256_fnmadd_pd(kd, _mm256_set1_pd(kLn2Lo), r[u]);
    p[u] = _mm256_set1_pd(kInvFact[13]);
  }
  for (int j = 12; j >= 0; --j)
    for (int u = 0; u < U; ++u) p[u] = _mm256_fmadd_pd(p[u], r[u], _mm256_set1_pd(kInvFact[j]));
  for (int u = 0; u < U; ++u) {
    const __m256d scale =
        _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_add_epi64(ki[u], _mm256_set1_epi64x(1023)), 52));
    y[u] = _mm256_andnot_pd(under[u], _mm256_mul_pd(va, _mm256_mul_pd(p[u], scale)));
  }
}

// The last n mod 4 elements go through a padded block, so every element takes
// the same path wherever it sits.
POSEMAP_AVX2 void scaled_exp_avx2(const double* in, double* out, std::ptrdiff_t n, double s, double alpha) {
  const __m256d vs = _mm256_set1_pd(s), va = _mm256_set1_pd(alpha);
  alignas(32) double tail_in[4] = {0, 0, 0, 0}, tail_out[4];
  for (std::ptrdiff_t i = 0; i < n; i += 4) {
    const bool whole = i + 4 <= n;
    if (!whole)
      for (std::ptrdiff_t j = i; j < n; ++j) tail_in[j - i] = in[j];
    const __m256d x = _mm256_mul_pd(vs, _mm256_loadu_pd(whole ? in + i : tail_in));
    __m256d y;
    exp4<1>(&x, va, &y);
    _mm256_storeu_pd(whole ? out + i : tail_out, y);
    if (!whole)
      for (std::ptrdiff_t j = i; j < n; ++j) out[j] = tail_out[j - i];
  }
}

// s · Σ_c (z_c − x_c)² for the four inducing inputs from at.
POSEMAP_AVX2 inline __m256d sqdist4(const double* Z, std::ptrdiff_t ldz, int q, const double* x, std::ptrdiff_t at,
                                    __m256d vs) {
  __m256d d2 = _mm256_setzero_pd();
  for (int c = 0; c < q; ++c) {
    const __m256d d = _mm256_sub_pd(_mm256_loadu_pd(Z + c * ldz + at), _mm256_set1_pd(x[c]));
    d2 = _mm256_fmadd_pd(d, d, d2);
  }
  return _mm256_mul_pd(vs, d2);
}

POSEMAP_AVX2 void scaled_exp_sqdist_avx2(const double* Z, std::ptrdiff_t ldz, int q, const double* x,
                                         std::ptrdiff_t n, double s, double alpha, double* out) {
  const __m256d vs = _mm256_set1_pd(s), va = _mm256_set1_pd(alpha);
  std::ptrdiff_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256d e[2] = {sqdist4(Z, ldz, q, x, i, vs), sqdist4(Z, ldz, q, x, i + 4, vs)};
    __m256d y[2];
    exp4<2>(e, va, y);
    _mm256_storeu_pd(out + i, y[0]);
    _mm256_storeu_pd(out + i + 4, y[1]);
  }
  // The rest by blocks of four, the last one padded; each lane's arithmetic
  // (FMA distances, one product, exp4) is the same as above.
  for (; i < n; i += 4) {
    const std::ptrdiff_t k = std::min<std::ptrdiff_t>(4, n - i);
    alignas(32) double e[4] = {0, 0, 0, 0}, y[4];
    for (std::ptrdiff_t j = 0; j < k; ++j) {
      double d2 = 0.0;
      for (int c = 0; c < q; ++c) {
        const double d = Z[c * ldz + i + j] - x[c];
        d2 = std::fma(d, d, d2);
      }
      e[j] = s * d2;
    }
    const __m256d ev = _mm256_load_pd(e);
    __m256d yv;
    exp4<1>(&ev, va, &yv);
    _mm256_store_pd(y, yv);
    for (std::ptrdiff_t j = 0; j < k; ++j) out[i + j] = y[j];
  }
}

POSEMAP_AVX2 inline double horizontal_sum(__m256d v) {
  const __m128d s = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
  return _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)));
}

// Latent dimensions up to kMaxQ keep their dot products in registers.
constexpr int kMaxQ = 4;

POSEMAP_AVX2 double weight_column_avx2(const double* h, const double* k, const double* Z, std::ptrdiff_t ldz, int q,
                                       const double* x, std::ptrdiff_t n, double* rs, double* HX,
                                       std::ptrdiff_t ldhx, double* hz) {
  __m256d sum = _mm256_setzero_pd(), dots[kMaxQ], xs[kMaxQ];
  for (int c = 0; c < q; ++c) {
    dots[c] = _mm256_setzero_pd();
    xs[c] = _mm256_set1_pd(x[c]);
  }
  std::ptrdiff_t m = 0;
  for (; m + 4 <= n; m += 4) {
    const __m256d v = _mm256_mul_pd(_mm256_loadu_pd(h + m), _mm256_loadu_pd(k + m));
    sum = _mm256_add_pd(sum, v);
    _mm256_storeu_pd(rs + m, _mm256_add_pd(_mm256_loadu_pd(rs + m), v));
    for (int c = 0; c < q; ++c) {
      dots[c] = _mm256_fmadd_pd(v, _mm256_loadu_pd(Z + c * ldz + m), dots[c]);
      double* hx = HX + c * ldhx + m;
      _mm256_storeu_pd(hx, _mm256_fmadd_pd(xs[c], v, _mm256_loadu_pd(hx)));
    }
  }
  double total = horizontal_sum(sum);
  for (int c = 0; c < q; ++c) hz[c] = horizontal_sum(dots[c]);
  return total + weight_rows(h, k, Z, ldz, q, x, m, n, rs, HX, ldhx, hz);
}
#undef POSEMAP_AVX2

bool have_avx2() {
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return ok;
}
#else
bool have_avx2() { return false; }
#endif

}  // namespace

bool vector_kernels_are_vectorised() { return have_avx2(); }

void scaled_exp(const double* in, double* out, std::ptrdiff_t n, double s, double alpha) {
#if defined(__x86_64__)
  if (have_avx2()) {
    scaled_exp_avx2(in, out, n, s, alpha);
    return;
  }
#endif
  for (std::ptrdiff_t i = 0; i < n; ++i) {
    const double x = s * in[i];
    out[i] = x < kLowest ? 0.0 : alpha * std::exp(x);
  }
}

void scaled_exp_sqdist(const double* Z, std::ptrdiff_t ldz, int q, const double* x, std::ptrdiff_t n, double s,
                       double alpha, double* out) {
#if defined(__x86_64__)
  if (have_avx2()) {
    scaled_exp_sqdist_avx2(Z, ldz, q, x, n, s, alpha, out);
    return;
  }
#endif
  for (std::ptrdiff_t m = 0; m < n; ++m) {
    double d2 = 0.0;
    for (int c = 0; c < q; ++c) {
      const double d = Z[c * ldz + m] - x[c];
      d2 += d * d;
    }
    const double e = s * d2;
    out[m] = e < kLowest ? 0.0 : alpha * std::exp(e);
  }
}

double weight_column(const double* h, const double* k, const double* Z, std::ptrdiff_t ldz, int q, const double* x,
                     std::ptrdiff_t n, double* rs, double* HX, std::ptrdiff_t ldhx, double* hz) {
#if defined(__x86_64__)
  if (have_avx2() && q <= kMaxQ) return weight_column_avx2(h, k, Z, ldz, q, x, n, rs, HX, ldhx, hz);
#endif
  for (int c = 0; c < q; ++c) hz[c] = 0.0;
  return weight_rows(h, k, Z, ldz, q, x, 0, n, rs, HX, ldhx, hz);
}

}  // namespace posemap::gp
