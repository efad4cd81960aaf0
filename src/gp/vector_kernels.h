// The sparse model's element-wise loops over M inducing inputs, vectorised
// where the CPU allows.  Eigen without -march runs them with SSE2 only, and
// at N = 20,000, M = 200 they were a sixth of an evaluation (the exponentials
// alone) and then about a seventh (the distances and the gradient's column
// step); these pick AVX2 + FMA kernels at run time and keep the binary
// portable.  Results do not depend on where an element sits in its array.
#pragma once

#include <cstddef>

namespace posemap::gp {

// out[i] = alpha · e^{s · in[i]} for i < n (in and out may be the same
// array).  Exponents below −708 give 0 (e^−708 ≈ 3·10⁻³⁰⁸: below any kernel
// value that matters); within [−708, 709] the relative error is about one
// ulp (the AVX2 kernel: Cody–Waite reduction, degree-13 polynomial).
void scaled_exp(const double* in, double* out, std::ptrdiff_t n, double s, double alpha);

// One column of the RBF cross kernel (docs/method.md eq. 3.1):
// out[m] = alpha · e^{s · Σ_c (Z[m + c·ldz] − x[c])²} for m < n, Z holding
// q columns of n inducing coordinates.  The exponential is scaled_exp's.
void scaled_exp_sqdist(const double* Z, std::ptrdiff_t ldz, int q, const double* x, std::ptrdiff_t n, double s,
                       double alpha, double* out);

// The per-row step of the sparse gradient (gp/sparse_objective.cpp, pass 2),
// with v[m] = h[m]·k[m] for m < n:  rs[m] += v[m];  HX[m + c·ldhx] += x[c]·v[m];
// hz[c] = Σ_m v[m] Z[m + c·ldz] (c < q).  Returns Σ_m v[m].
double weight_column(const double* h, const double* k, const double* Z, std::ptrdiff_t ldz, int q, const double* x,
                     std::ptrdiff_t n, double* rs, double* HX, std::ptrdiff_t ldhx, double* hz);

// True when these run their AVX2 kernels on this CPU.
bool vector_kernels_are_vectorised();

}  // namespace posemap::gp
