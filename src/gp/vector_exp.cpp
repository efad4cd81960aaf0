#include "gp/vector_exp.h"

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

#if defined(__x86_64__)
__attribute__((target("avx2,fma"))) void scaled_exp_avx2(const double* in, double* out, std::ptrdiff_t n,
                                                          double s, double alpha) {
  const __m256d vs = _mm256_set1_pd(s), va = _mm256_set1_pd(alpha);
  const __m256d lo = _mm256_set1_pd(kLowest), hi = _mm256_set1_pd(kHighest);
  const __m256d log2e = _mm256_set1_pd(kLog2e), shift = _mm256_set1_pd(kShift);
  const __m256d ln2hi = _mm256_set1_pd(kLn2Hi), ln2lo = _mm256_set1_pd(kLn2Lo);
  const __m256i bias = _mm256_set1_epi64x(1023);
  // The last n mod 4 go through a padded block, so every element takes the
  // same path wherever it sits.
  alignas(32) double tail_in[4] = {0, 0, 0, 0}, tail_out[4];
  for (std::ptrdiff_t i = 0; i < n; i += 4) {
    const bool whole = i + 4 <= n;
    if (!whole)
      for (std::ptrdiff_t j = i; j < n; ++j) tail_in[j - i] = in[j];
    const __m256d x0 = _mm256_mul_pd(vs, _mm256_loadu_pd(whole ? in + i : tail_in));
    const __m256d under = _mm256_cmp_pd(x0, lo, _CMP_LT_OQ);
    const __m256d x = _mm256_min_pd(_mm256_max_pd(x0, lo), hi);
    __m256d kd = _mm256_fmadd_pd(x, log2e, shift);
    const __m256i ki = _mm256_castpd_si256(kd);
    kd = _mm256_sub_pd(kd, shift);
    __m256d r = _mm256_fnmadd_pd(kd, ln2hi, x);
    r = _mm256_fnmadd_pd(kd, ln2lo, r);
    __m256d p = _mm256_set1_pd(kInvFact[13]);
    for (int j = 12; j >= 0; --j) p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(kInvFact[j]));
    const __m256d scale = _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_add_epi64(ki, bias), 52));
    const __m256d y = _mm256_mul_pd(va, _mm256_mul_pd(p, scale));
    _mm256_storeu_pd(whole ? out + i : tail_out, _mm256_andnot_pd(under, y));
    if (!whole)
      for (std::ptrdiff_t j = i; j < n; ++j) out[j] = tail_out[j - i];
  }
}

bool have_avx2() {
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return ok;
}
#else
bool have_avx2() { return false; }
#endif

}  // namespace

bool scaled_exp_is_vectorised() { return have_avx2(); }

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

}  // namespace posemap::gp
