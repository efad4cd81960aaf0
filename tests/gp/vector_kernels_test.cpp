// The vectorised kernels against plain loops: scaled_exp against std::exp
// (about one ulp on the exponents the kernels use, 0 below −708, every array
// length with the padded tail, in place); the RBF column for several latent
// dimensions and every length; the gradient's column step for latent
// dimensions inside and beyond the registers' reach.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "gp/vector_kernels.h"

namespace posemap::gp {
namespace {

TEST(ScaledExp, MatchesStdExpToAboutOneUlp) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 700.0);
  std::vector<double> in(10007), out(in.size());
  for (double& v : in) v = u(rng);
  in[0] = 0.0;
  in[1] = 1e-300;
  scaled_exp(in.data(), out.data(), static_cast<std::ptrdiff_t>(in.size()), -1.0, 1.0);
  double worst = 0.0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const double ref = std::exp(-in[i]);
    worst = std::max(worst, std::abs(out[i] - ref) / ref);
  }
  EXPECT_LE(worst, 4e-16) << (vector_kernels_are_vectorised() ? "AVX2 kernel" : "std::exp loop");
  EXPECT_EQ(out[0], 1.0);
  EXPECT_EQ(out[1], 1.0);
}

TEST(ScaledExp, ScalesAndUnderflowsToZero) {
  const std::vector<double> in = {0.0, 1.0, 2.0, 354.0, 354.5, 800.0, 1e6};
  std::vector<double> out(in.size());
  scaled_exp(in.data(), out.data(), static_cast<std::ptrdiff_t>(in.size()), -2.0, 3.0);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(out[i], 3.0 * std::exp(-2.0 * in[i]), 1e-15 * out[i]) << i;
  for (std::size_t i = 4; i < in.size(); ++i) EXPECT_EQ(out[i], 0.0) << in[i];
}

TEST(ScaledExp, EveryLengthAndInPlaceGiveTheSameValues) {
  std::vector<double> in(13);
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = 0.37 * static_cast<double>(i);
  std::vector<double> whole(in.size());
  scaled_exp(in.data(), whole.data(), static_cast<std::ptrdiff_t>(in.size()), -1.5, 0.5);
  for (std::ptrdiff_t n = 0; n <= static_cast<std::ptrdiff_t>(in.size()); ++n) {
    std::vector<double> a(in.begin(), in.begin() + n);
    scaled_exp(a.data(), a.data(), n, -1.5, 0.5);  // in place
    for (std::ptrdiff_t i = 0; i < n; ++i)
      EXPECT_EQ(a[static_cast<std::size_t>(i)], whole[static_cast<std::size_t>(i)]) << "n = " << n << ", i = " << i;
  }
}

// Z column-major (n × q, leading dimension ld ≥ n) with values on the scale
// of a latent space.
std::vector<double> inducing(std::ptrdiff_t ld, int q, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.5);
  std::vector<double> Z(static_cast<std::size_t>(ld * q));
  for (double& v : Z) v = g(rng);
  return Z;
}

TEST(ScaledExpSqdist, MatchesTheKernelFormulaForEveryLatentDimension) {
  std::mt19937_64 rng(11);
  for (int q : {1, 2, 3, 5}) {
    const std::ptrdiff_t n = 203, ld = 211;
    const std::vector<double> Z = inducing(ld, q, rng);
    std::vector<double> x(static_cast<std::size_t>(q)), out(static_cast<std::size_t>(n));
    for (double& v : x) v = 0.7;
    scaled_exp_sqdist(Z.data(), ld, q, x.data(), n, -0.8, 2.5, out.data());
    for (std::ptrdiff_t m = 0; m < n; ++m) {
      double d2 = 0.0;
      for (int c = 0; c < q; ++c) d2 += std::pow(Z[static_cast<std::size_t>(c * ld + m)] - x[static_cast<std::size_t>(c)], 2);
      const double ref = 2.5 * std::exp(-0.8 * d2);
      EXPECT_NEAR(out[static_cast<std::size_t>(m)], ref, 1e-14 * ref + 1e-300) << "q = " << q << ", m = " << m;
    }
  }
}

TEST(ScaledExpSqdist, EveryLengthGivesTheSameValues) {
  std::mt19937_64 rng(12);
  const int q = 2;
  const std::ptrdiff_t ld = 40;
  const std::vector<double> Z = inducing(ld, q, rng);
  const double x[2] = {0.2, -0.4};
  std::vector<double> whole(static_cast<std::size_t>(ld));
  scaled_exp_sqdist(Z.data(), ld, q, x, ld, -1.1, 0.9, whole.data());
  for (std::ptrdiff_t n = 0; n <= ld; ++n) {
    std::vector<double> part(static_cast<std::size_t>(n) + 1, -1.0);
    scaled_exp_sqdist(Z.data(), ld, q, x, n, -1.1, 0.9, part.data());
    for (std::ptrdiff_t m = 0; m < n; ++m)
      EXPECT_EQ(part[static_cast<std::size_t>(m)], whole[static_cast<std::size_t>(m)]) << "n = " << n << ", m = " << m;
    EXPECT_EQ(part[static_cast<std::size_t>(n)], -1.0) << "n = " << n << ": wrote past the end";
  }
}

TEST(WeightColumn, MatchesThePlainStepInsideAndBeyondTheRegisters) {
  std::mt19937_64 rng(13);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int q : {1, 2, 4, 6}) {
    for (std::ptrdiff_t n : {0, 3, 8, 201}) {
      const std::ptrdiff_t ld = n + 3;
      const std::vector<double> Z = inducing(ld, q, rng);
      std::vector<double> h(static_cast<std::size_t>(n)), k(h.size()), rs(h.size()), x(static_cast<std::size_t>(q));
      std::vector<double> HX(static_cast<std::size_t>(ld * q));
      for (auto* v : {&h, &k, &rs, &x, &HX})
        for (double& e : *v) e = g(rng);
      std::vector<double> h2 = h, rs2 = rs, HX2 = HX, hz(static_cast<std::size_t>(q)), hz2(hz.size(), 0.0);
      const double total = weight_column(h.data(), k.data(), Z.data(), ld, q, x.data(), n, rs.data(), HX.data(), ld,
                                         hz.data());
      double total2 = 0.0;
      for (std::size_t m = 0; m < h2.size(); ++m) {
        h2[m] *= k[m];
        total2 += h2[m];
        rs2[m] += h2[m];
        for (int c = 0; c < q; ++c) {
          const std::size_t at = static_cast<std::size_t>(c * ld) + m;
          hz2[static_cast<std::size_t>(c)] += h2[m] * Z[at];
          HX2[at] += x[static_cast<std::size_t>(c)] * h2[m];
        }
      }
      const std::string where = "q = " + std::to_string(q) + ", n = " + std::to_string(n);
      EXPECT_NEAR(total, total2, 1e-12) << where;
      for (std::size_t m = 0; m < h2.size(); ++m) EXPECT_EQ(rs[m], rs2[m]) << where;
      for (std::size_t i = 0; i < HX.size(); ++i) EXPECT_NEAR(HX[i], HX2[i], 1e-14) << where << ", at " << i;
      for (int c = 0; c < q; ++c) EXPECT_NEAR(hz[static_cast<std::size_t>(c)], hz2[static_cast<std::size_t>(c)], 1e-12) << where;
    }
  }
}

}  // namespace
}  // namespace posemap::gp
