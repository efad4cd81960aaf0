// scaled_exp against std::exp: about one ulp on the exponents the kernels
// use, 0 below −708, every array length (the padded tail included), in place.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "gp/vector_exp.h"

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
  EXPECT_LE(worst, 4e-16) << (scaled_exp_is_vectorised() ? "AVX2 kernel" : "std::exp loop");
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

}  // namespace
}  // namespace posemap::gp
