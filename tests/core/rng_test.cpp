// Tests of the counter-based normal streams: statistics, determinism, independence of keys.
#include "amppi/core/rng.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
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

TEST(NormalStream, FirstValuesArePinned) {
  // The stream's first values for one key: a change to the generator, the transform or their
  // rounding shows here. Every build without fused multiply-adds must give these bits (the AVX2
  // clone, the baseline, -O0, any thread); where the compiler may fuse a * b + c (an FMA target
  // with -ffp-contract=fast) the last bits may move, so there the check allows 2^-20 relative.
  const std::vector<float> pinned = {
      -0x1.1111cap-2f, -0x1.a01f34p-3f, -0x1.6e136p-2f,  -0x1.08f61p-4f,  0x1.99710ap+1f,
      0x1.858ed6p+0f,  0x1.783fd6p-1f,  -0x1.6ccd38p-1f, -0x1.533376p-1f, 0x1.cbb09cp-1f,
      0x1.d084fp+0f,   -0x1.0437fep+1f, -0x1.9de1dcp+0f, -0x1.f7a8b6p-2f, -0x1.16cf86p-1f,
      0x1.b34bdcp+0f,  0x1.886852p-2f,  -0x1.0c336ep+1f, -0x1.1abd8ep+1f, 0x1.8fbe3p+0f};
  const auto x = draw({1, 2, 3, 4}, pinned.size());
  for (std::size_t i = 0; i < pinned.size(); ++i) {
#if defined(__FMA__) || defined(__aarch64__)
    EXPECT_NEAR(x[i], pinned[i], 0x1.0p-20f * std::max(1.0f, std::abs(pinned[i]))) << i;
#else
    EXPECT_EQ(x[i], pinned[i]) << "element " << i;
#endif
  }
}

TEST(NormalStreamLog, WithinThreeUlpOfStdLogForEveryUniformTheStreamDraws) {
  // The radius uniforms are (j + 1) 2^-24, j in [0, 2^24): all of them, checked exhaustively.
  double worst_ulp = 0.0;
  for (std::uint32_t j = 0; j < (1U << 24); ++j) {
    const float u = (static_cast<float>(j) + 1.0f) * 0x1.0p-24f;
    const double exact = std::log(static_cast<double>(u));
    const float got = rng_detail::log_unit(u);
    if (exact == 0.0) {
      ASSERT_EQ(got, 0.0f);
      continue;
    }
    const float rounded = static_cast<float>(std::abs(exact));
    const double ulp = std::nextafter(rounded, INFINITY) - rounded;
    worst_ulp = std::max(worst_ulp, std::abs(static_cast<double>(got) - exact) / ulp);
    ASSERT_LE(got, 0.0f) << "u = " << u;  // so -2 ln u >= 0 under the square root
  }
  EXPECT_LT(worst_ulp, 3.0);
}

TEST(NormalStream, AllValuesFinite) {
  for (const float v : draw({42, 0, 0, 0}, 100000)) ASSERT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace amppi
