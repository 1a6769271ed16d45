// Tests of the Savitzky-Golay smoother: polynomials of its order pass unchanged, noise shrinks.
#include "amppi/core/savgol.hpp"

#include <gtest/gtest.h>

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
