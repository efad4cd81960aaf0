// Rotation helpers of the encodings (declared in motion/encoding.h): Euler
// angles <-> matrices, and the exponential map both ways.
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>

#include "motion/encoding.h"
#include "motion/encoding_state.h"

namespace posemap::motion {

// ---------------------------------------------------------------------------
// Rotation helpers

Eigen::Matrix3d euler_to_matrix(const std::array<int, 3>& axes, const Eigen::Vector3d& e) {
  return (Eigen::AngleAxisd(e[0], Eigen::Vector3d::Unit(axes[0])) *
          Eigen::AngleAxisd(e[1], Eigen::Vector3d::Unit(axes[1])) *
          Eigen::AngleAxisd(e[2], Eigen::Vector3d::Unit(axes[2])))
      .toRotationMatrix();
}

Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& r, const std::array<int, 3>& axes, const Eigen::Vector3d& near) {
  const int i = axes[0], j = axes[1], k = axes[2];
  // +1 when (i, j, k) is a cyclic permutation of (x, y, z).
  const double e = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  // First angle and the middle one from well-conditioned entries; the last
  // from what remains after removing the first two, so the composition
  // reproduces R to rounding even at gimbal lock.
  double a = std::atan2(-e * r(j, k), r(k, k));
  double b = std::atan2(e * r(i, k), std::sqrt(r(i, i) * r(i, i) + r(i, j) * r(i, j)));
  Eigen::Matrix3d rest = (Eigen::AngleAxisd(a, Eigen::Vector3d::Unit(i)) * Eigen::AngleAxisd(b, Eigen::Vector3d::Unit(j)))
                             .toRotationMatrix()
                             .transpose() *
                         r;
  int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
  double c = std::atan2(rest(k2, k1), rest(k1, k1));
  // The other solution: R_i(a+π) R_j(π−b) R_k(c+π) is the same rotation.
  Eigen::Vector3d s1(nearest(a, near[0]), nearest(b, near[1]), nearest(c, near[2]));
  Eigen::Vector3d s2(nearest(a + kPi, near[0]), nearest(kPi - b, near[1]), nearest(c + kPi, near[2]));
  return (s1 - near).squaredNorm() <= (s2 - near).squaredNorm() ? s1 : s2;
}

namespace {
// 1/n! for n = 0..25, computed at compile time (no literal to mistype).
constexpr std::array<double, 26> kInverseFactorial = [] {
  std::array<double, 26> f{};
  double p = 1.0;
  for (int n = 0; n < 26; ++n) {
    if (n > 0) p *= n;
    f[static_cast<size_t>(n)] = 1.0 / p;
  }
  return f;
}();
}  // namespace

Eigen::Matrix3d exp_rotation(const Eigen::Vector3d& v) {
  Eigen::Matrix3d r;
  exp_rotations(v.data(), 1, &r);
  return r;
}

void exp_rotations(const double* v, int n, Eigen::Matrix3d* out) {
  // The quaternion (cos(θ/2), sin(θ/2)/θ · v).  For θ ≤ π (nearly every
  // joint: the grid's decoding calls this for each joint of each cell) both
  // come from their series in u = θ²/4, twelve terms each:
  //   cos(θ/2) = Σ (−u)^k/(2k)!,  sin(θ/2)/θ = ½ Σ (−u)^k/(2k+1)!,
  // whose first dropped term is below 10⁻²⁰ at u = π²/4; the rounding is a
  // few 10⁻¹⁶ (tests/motion/encoding_test.cpp), two short chains of
  // multiply-adds instead of a sincos call and a division, and no special
  // case at θ = 0.  Beyond π, sincos.  In blocks of up to 8 vectors the
  // series steps run across the block (independent lanes the compiler can
  // vectorise), so the chains overlap instead of waiting on each other.
  constexpr int kBlock = 8;
  for (int b0 = 0; b0 < n; b0 += kBlock) {
    const int m = std::min(kBlock, n - b0);
    double u[kBlock], c[kBlock], h[kBlock];
    for (int i = 0; i < m; ++i) {
      const double* x = v + 3 * (b0 + i);
      u[i] = 0.25 * Eigen::Vector3d(x[0], x[1], x[2]).squaredNorm();
      c[i] = 0.0;
      h[i] = 0.0;
    }
    for (int k = 11; k >= 0; --k) {
      const double sign = k % 2 == 0 ? 1.0 : -1.0;
      const double ck = sign * kInverseFactorial[static_cast<size_t>(2 * k)];
      const double hk = sign * kInverseFactorial[static_cast<size_t>(2 * k + 1)];
      for (int i = 0; i < m; ++i) {
        c[i] = c[i] * u[i] + ck;
        h[i] = h[i] * u[i] + hk;
      }
    }
    for (int i = 0; i < m; ++i) {
      const double* x = v + 3 * (b0 + i);
      double half_cos = c[i], s = 0.5 * h[i];
      if (!(u[i] <= 0.25 * kPi * kPi)) {  // θ > π (u = θ²/4 exactly: a power of 2)
        const double theta = std::sqrt(4.0 * u[i]);
        double half_sin = 0.0;
        ::sincos(0.5 * theta, &half_sin, &half_cos);
        s = half_sin / theta;
      }
      out[b0 + i] = Eigen::Quaterniond(half_cos, s * x[0], s * x[1], s * x[2]).toRotationMatrix();
    }
  }
}

Eigen::Vector3d log_rotation(const Eigen::Matrix3d& r, const Eigen::Vector3d& near) {
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  Eigen::Vector3d u = q.vec();
  double s = u.norm();
  if (s < 1e-12) {
    // Identity: the equivalent vectors are 2πk·n for any axis n.
    double rn = near.norm();
    if (rn < kPi) return 2.0 * u;
    return near / rn * (kTwoPi * std::round(rn / kTwoPi));
  }
  double theta = 2.0 * std::atan2(s, q.w());  // in [0, π]
  Eigen::Vector3d n = u / s;
  // The π flip: (θ + 2πk)·n are all the same rotation; keep the one nearest
  // `near` (the previous frame), so a rotation passing through π stays
  // continuous instead of jumping from +π·n to −π·n.
  double k = std::round((n.dot(near) - theta) / kTwoPi);
  return (theta + kTwoPi * k) * n;
}

}  // namespace posemap::motion
