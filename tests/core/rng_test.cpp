// Tests of the counter-based normal streams: statistics, determinism, independence of keys.
#include "amppi/core/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace amppi {
namespace {

std::vector<float> draw(const StreamKey& key, std::size_t n) {
  std::vector<float> out(n);
  NormalStream(key).fill(out.data(), n);
  return out;
}

TEST(NormalStream, HasStandardNormalMoments) {
  const auto x = draw({1, 2, 3, 4}, 200001);  // odd: exercises the last, unpaired element
  double m1 = 0, m2 = 0, m4 = 0;
  int beyond2 = 0;
  for (float v : x) {
    m1 += v;
    m2 += double(v) * v;
    m4 += double(v) * v * v * v;
    if (std::abs(v) > 2.0f) ++beyond2;
  }
  const double n = static_cast<double>(x.size());
  EXPECT_NEAR(m1 / n, 0.0, 0.01);       // 4.5 standard errors
  EXPECT_NEAR(m2 / n, 1.0, 0.015);
  EXPECT_NEAR(m4 / n, 3.0, 0.08);
  EXPECT_NEAR(beyond2 / n, 0.0455, 0.003);
}

TEST(NormalStream, IsAFunctionOfKeyAndCounterOnly) {
  const auto a = draw({9, 1, 0, 5}, 64);
  const auto b = draw({9, 1, 0, 5}, 64);
  EXPECT_EQ(a, b);
}

TEST(NormalStream, DifferentKeysAreUncorrelated) {
  // Neighbouring rollouts, iterations and updates must not share noise.
  const std::size_t n = 20000;
  const auto base = draw({0, 0, 0, 0}, n);
  for (const StreamKey key : {StreamKey{0, 0, 0, 1}, StreamKey{0, 0, 1, 0},
                              StreamKey{0, 1, 0, 0}, StreamKey{1, 0, 0, 0}}) {
    const auto other = draw(key, n);
    double dot = 0;
    int equal = 0;
    for (std::size_t i = 0; i < n; ++i) {
      dot += double(base[i]) * other[i];
      if (base[i] == other[i]) ++equal;
    }
    EXPECT_NEAR(dot / n, 0.0, 0.03);  // ~4 standard errors
    EXPECT_LT(equal, 3);
  }
}

TEST(NormalStream, ElementsDoNotDependOnHowManyAreDrawn) {
  const auto long_draw = draw({3, 1, 4, 1}, 1000);
  const auto short_draw = draw({3, 1, 4, 1}, 37);
  for (std::size_t i = 0; i < short_draw.size(); ++i) EXPECT_EQ(long_draw[i], short_draw[i]);
}

TEST(NormalStream, AllValuesFinite) {
  for (const float v : draw({42, 0, 0, 0}, 100000)) ASSERT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace amppi
