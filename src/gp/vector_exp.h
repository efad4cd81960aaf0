// e^x over an array, vectorised where the CPU allows.  The sparse model's
// cross kernel K_uf takes N·M exponentials per evaluation, and Eigen's exp
// without -march runs them with SSE2 only (about a sixth of the evaluation
// at N = 20,000, M = 200); this picks an AVX2 + FMA kernel at run time and
// keeps the binary portable.
#pragma once

#include <cstddef>

namespace posemap::gp {

// out[i] = alpha · e^{s · in[i]} for i < n (in and out may be the same
// array).  Exponents below −708 give 0 (e^−708 ≈ 3·10⁻³⁰⁸: below any kernel
// value that matters); within [−708, 709] the relative error is about one
// ulp (the AVX2 kernel: Cody–Waite reduction, degree-13 polynomial).
void scaled_exp(const double* in, double* out, std::ptrdiff_t n, double s, double alpha);

// True when scaled_exp runs its AVX2 kernel on this CPU.
bool scaled_exp_is_vectorised();

}  // namespace posemap::gp
