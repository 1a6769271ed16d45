// Tests of the Savitzky-Golay smoother: polynomials of its order pass unchanged, noise shrinks
// as the filter's weights say.
#include "amppi/core/savgol.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace amppi {
namespace {

using V1 = Eigen::Matrix<double, 1, 1>;

std::vector<V1> polynomial(int n, std::vector<double> c) {
  std::vector<V1> x(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    double v = 0, p = 1;
    for (double ci : c) {
      v += ci * p;
      p *= i;
    }
    x[static_cast<std::size_t>(i)] = V1(v);
  }
  return x;
}

TEST(SavitzkyGolay, KeepsPolynomialsOfItsOrderEverywhere) {
  for (int order : {0, 1, 2, 3}) {
    std::vector<double> coeffs(static_cast<std::size_t>(order + 1), 0.3);
    const auto x = polynomial(30, coeffs);
    std::vector<V1> out(x.size());
    SavitzkyGolay(7, order).smooth(x, out, 0);
    for (std::size_t i = 0; i < x.size(); ++i) {
      EXPECT_NEAR(out[i][0], x[i][0], 1e-8 * (1 + std::abs(x[i][0]))) << order << " " << i;
    }
  }
}

// White noise of variance s^2 on a polynomial of the filter's order: an interior output's error
// has variance s^2 times the sum of the squared weights of the centre row, 1/7 for W = 7 at
// orders 0 and 1, 1/3 at orders 2 and 3 (the weights (-2, 3, 6, 7, 6, 3, -2) / 21). Checked
// over 400 points of a fixed sequence within 25 % (a filter that passed its input on would
// keep the ratio at 1).
TEST(SavitzkyGolay, ShrinksNoiseByTheSumOfItsSquaredWeights) {
  constexpr int n = 400;
  std::uint64_t seed = 12345;
  const auto uniform = [&seed] {  // in [-1, 1), the same everywhere (unlike std:: distributions)
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(seed >> 11) * 0x1.0p-52 - 1.0;
  };
  std::vector<double> noise(n);
  for (double& e : noise) e = uniform();
  for (int order : {0, 1, 2, 3}) {
    const auto clean = polynomial(n, std::vector<double>(static_cast<std::size_t>(order + 1), 1e-3));
    std::vector<V1> x(clean);
    for (std::size_t i = 0; i < x.size(); ++i) x[i][0] += noise[i];
    std::vector<V1> out(x.size());
    SavitzkyGolay(7, order).smooth(x, out, 0);
    double before = 0.0, after = 0.0;
    for (std::size_t i = 3; i + 3 < x.size(); ++i) {  // the interior: centred windows
      before += noise[i] * noise[i];
      after += (out[i][0] - clean[i][0]) * (out[i][0] - clean[i][0]);
    }
    const double expected = order < 2 ? 1.0 / 7.0 : 1.0 / 3.0;
    EXPECT_NEAR(after / before, expected, 0.25 * expected) << "order " << order;
  }
}

TEST(SavitzkyGolay, Order0IsAMovingAverage) {
  std::vector<V1> x = {V1(0), V1(3), V1(0), V1(3), V1(0)};
  std::vector<V1> out(x.size());
  SavitzkyGolay(3, 0).smooth(x, out, 0);
  EXPECT_NEAR(out[2][0], 2.0, 1e-12);
  EXPECT_NEAR(out[0][0], 1.0, 1e-12);  // the first window's mean
}

TEST(SavitzkyGolay, LeavesEntriesBeforeFirstAlone) {
  const auto x = polynomial(10, {1.0, 2.0});
  std::vector<V1> out(x.size(), V1(-7));
  SavitzkyGolay(5, 1).smooth(x, out, 3);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(out[i][0], -7);
  for (std::size_t i = 3; i < 10; ++i) EXPECT_NEAR(out[i][0], x[i][0], 1e-10);
}

TEST(SavitzkyGolay, RejectsBadWindows) {
  EXPECT_THROW(SavitzkyGolay(4, 1), std::invalid_argument);
  EXPECT_THROW(SavitzkyGolay(5, 5), std::invalid_argument);
  EXPECT_THROW(SavitzkyGolay(-1, 0), std::invalid_argument);
  std::vector<V1> x(3), out(3);
  EXPECT_THROW(SavitzkyGolay(5, 1).smooth(x, out, 0), std::invalid_argument);
}

}  // namespace
}  // namespace amppi
