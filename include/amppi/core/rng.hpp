// Counter-based random streams: the noise of a rollout is a pure function of
// (seed, update, iteration, rollout), so results do not depend on the number of threads.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#endif

#include "amppi/core/lanes.hpp"
#include "amppi/core/target_clones.hpp"

// fill() stays out of line: compiled on its own, its fixed eight-lane loops vectorise, while
// inlined into a caller's loop GCC 12 has been seen to unroll them into scalar code first.
#if defined(__GNUC__) || defined(__clang__)
#define AMPPI_NOINLINE [[gnu::noinline]]
#else
#define AMPPI_NOINLINE
#endif

namespace amppi {

/// SplitMix64's increment: the odd integer nearest 2^64 / golden ratio.
inline constexpr std::uint64_t kSplitMixIncrement = 0x9E3779B97F4A7C15ULL;

/// SplitMix64's finaliser: a bijective 64-bit mixer (Steele, Lea, Flood 2014).
[[nodiscard]] constexpr std::uint64_t mix64(std::uint64_t z) noexcept {
  z += kSplitMixIncrement;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// Identifies one random stream. Equal keys give equal streams on every machine and thread.
struct StreamKey {
  std::uint64_t seed = 0;       ///< SolverConfig::seed.
  std::uint64_t update = 0;     ///< Index of the solver update (Solver::updates()).
  std::uint64_t iteration = 0;  ///< Iteration within the update.
  std::uint64_t rollout = 0;    ///< Rollout slot k within the iteration.

  /// The 64-bit stream identifier: the four fields chained through a bijective mixer.
  [[nodiscard]] constexpr std::uint64_t hash() const noexcept {
    return mix64(mix64(mix64(mix64(seed) ^ update) ^ iteration) ^ rollout);
  }
};

namespace rng_detail {

/// ln(u) for u in (0, 1], in float, within 3 ulp (2.5 at worst over every uniform the stream
/// draws, tested exhaustively), and <= 0 so that -2 ln u has a real square root. Plain
/// lane-wise operations and no library call, so that a loop of it vectorises at any width and
/// gives the same bits at each: u = 2^e m with m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh(s)
/// with s = (m - 1) / (m + 1), |s| <= 0.172, by its series to s^9 (truncation below 1e-9
/// relative).
[[nodiscard]] AMPPI_LANES_INLINE float log_unit(float u) noexcept {
  // Arithmetic, not branches or selects, so that the loop around it stays one basic block.
  const auto bits = std::bit_cast<std::uint32_t>(u);
  const std::uint32_t mantissa = bits & 0x007FFFFFU;
  const std::uint32_t above_sqrt2 = mantissa > 0x3504F3U ? 1U : 0U;  // sqrt(2)'s mantissa
  const float m = std::bit_cast<float>(mantissa | (0x3F800000U - (above_sqrt2 << 23)));
  const float e = static_cast<float>(static_cast<std::int32_t>((bits >> 23) + above_sqrt2) - 127);
  const float f = m - 1.0f;
  const float s = f / (2.0f + f);
  const float z = s * s;
  const float atanh_series =
      1.0f + z * (1.0f / 3 + z * (1.0f / 5 + z * (1.0f / 7 + z * (1.0f / 9))));
  return e * std::numbers::ln2_v<float> + 2.0f * s * atanh_series;
}

}  // namespace rng_detail

/// Standard normal numbers of one stream, drawn in blocks.
///
/// The stream identifier seeds eight xoshiro128+ generators (Blackman and Vigna), one per
/// lane, through SplitMix64; the lanes step together. Pairs of uniforms become normals by the
/// Box-Muller transform in `float`: the logarithm from rng_detail::log_unit, sin and cos from
/// polynomials (error below 2e-6, far under any sampling error) instead of library calls with
/// full range reduction. Float limits the tails to about 5.8 sigma, which sampling-based control
/// never misses; speed matters more because sampling dominates the solver's own cost.
///
/// Everything is plain lane-wise IEEE arithmetic with no library call and no estimate
/// instruction, so the compiler vectorises it at whatever width the target has, and the values
/// are the same bits on every machine, thread and vector width, except where the compiler fuses
/// a * b + c (FMA targets with `-ffp-contract=fast`: the last bits may differ there).
/// tests/core/rng_test.cpp pins the first values of a stream. Element i depends only on
/// (key, i): streams never depend on threads.
class NormalStream {
 public:
  static constexpr std::size_t lanes = 8;  ///< Generators stepped together.

  /// Seeds the lanes from key.hash(); equal keys give equal streams.
  explicit NormalStream(const StreamKey& key) noexcept { seed(key.hash()); }

  /// Writes the stream's next n elements to out[0, n). Blocks of 16: the first 8 elements of a
  /// block are r cos(2h), the next 8 r sin(2h) of the same 8 pairs (the elements are i.i.d., so
  /// the layout is free, and this one keeps every loop eight lanes wide). Compiled for AVX2 and
  /// for the baseline where AMPPI_TARGET_CLONES is on (see amppi/core/target_clones.hpp); both
  /// give the same bits.
  AMPPI_TARGET_CLONES AMPPI_NOINLINE void fill(float* out, std::size_t n) noexcept {
    for (std::size_t begin = 0; begin < n; begin += 2 * lanes) {
      alignas(32) float radius[lanes];
      alignas(32) float h[lanes];
      alignas(32) float pair[2 * lanes];
      next(radius, 1.0f, 0.0f);  // in (0, 1]
      next(h, 0.0f, -0.5f);      // in [-0.5, 0.5)
      for (std::size_t i = 0; i < lanes; ++i) radius[i] = -2.0f * rng_detail::log_unit(radius[i]);
      sqrt_lanes(radius);
      for (std::size_t i = 0; i < lanes; ++i) {
        // The angle is 2h with h = pi u in [-pi/2, pi/2): Taylor polynomials of sin h and cos h
        // to degree 9 and 10, then the double-angle formulas.
        const float a = h[i] * std::numbers::pi_v<float>;
        const float a2 = a * a;
        const float sin_a =
            a * (1.0f + a2 * (-1.0f / 6 + a2 * (1.0f / 120 + a2 * (-1.0f / 5040 +
                                                                   a2 * (1.0f / 362880)))));
        const float cos_a =
            1.0f + a2 * (-0.5f + a2 * (1.0f / 24 + a2 * (-1.0f / 720 +
                                                         a2 * (1.0f / 40320 -
                                                               a2 * (1.0f / 3628800)))));
        pair[i] = radius[i] * (cos_a * cos_a - sin_a * sin_a);
        pair[lanes + i] = 2.0f * radius[i] * sin_a * cos_a;
      }
      const std::size_t count = std::min(n - begin, 2 * lanes);
      std::copy_n(pair, count, out + begin);
    }
  }

 private:
  /// Seeds lane l from mix64(z + (2l + 1) golden) and mix64(z + (2l + 2) golden), the numbers
  /// the running sum z += golden gives, written per lane so that the 16 finalisers are
  /// independent and vectorise (AVX2 clone).
  /// Seeding is most of a short stream's cost: a 15-step, one-input rollout draws one block.
  AMPPI_TARGET_CLONES AMPPI_NOINLINE void seed(std::uint64_t z) noexcept {
    constexpr std::uint64_t golden = kSplitMixIncrement;
    alignas(64) std::uint64_t a[lanes];
    alignas(64) std::uint64_t b[lanes];
    for (std::size_t lane = 0; lane < lanes; ++lane) {
      a[lane] = mix64(z + (2 * lane + 1) * golden);
      b[lane] = mix64(z + (2 * lane + 2) * golden);
    }
    for (std::size_t lane = 0; lane < lanes; ++lane) {
      s0_[lane] = static_cast<std::uint32_t>(a[lane]);
      s1_[lane] = static_cast<std::uint32_t>(a[lane] >> 32);
      s2_[lane] = static_cast<std::uint32_t>(b[lane]);
      s3_[lane] = static_cast<std::uint32_t>(b[lane] >> 32) | 1U;  // never the all-zero state
    }
  }

  /// x = sqrt(x) on the eight lanes, exactly rounded as IEEE 754 requires (so the same bits
  /// everywhere). On x86 by the SSE instruction, because std::sqrt in a loop does not vectorise
  /// where it may set errno; not through Eigen, whose float sqrt is an rsqrt estimate and a
  /// Newton step under EIGEN_FAST_MATH, and rsqrt's estimate differs between CPU vendors.
  AMPPI_LANES_INLINE static void sqrt_lanes(float* x) noexcept {
#if defined(__SSE__) || defined(__x86_64__)
    for (std::size_t i = 0; i < lanes; i += 4) _mm_store_ps(x + i, _mm_sqrt_ps(_mm_load_ps(x + i)));
#else
    for (std::size_t i = 0; i < lanes; ++i) x[i] = std::sqrt(x[i]);
#endif
  }

  /// One step of the eight xoshiro128+ lanes, as floats: (top 24 bits + offset) * 2^-24 + shift.
  AMPPI_LANES_INLINE void next(float* out, float offset, float shift) noexcept {
    for (std::size_t i = 0; i < lanes; ++i) {
      const std::uint32_t result = s0_[i] + s3_[i];
      const std::uint32_t t = s1_[i] << 9;
      s2_[i] ^= s0_[i];
      s3_[i] ^= s1_[i];
      s1_[i] ^= s2_[i];
      s0_[i] ^= s3_[i];
      s2_[i] ^= t;
      s3_[i] = (s3_[i] << 11) | (s3_[i] >> 21);
      out[i] = (static_cast<float>(static_cast<std::int32_t>(result >> 8)) + offset) * 0x1.0p-24f +
               shift;
    }
  }

  alignas(32) std::uint32_t s0_[lanes];
  alignas(32) std::uint32_t s1_[lanes];
  alignas(32) std::uint32_t s2_[lanes];
  alignas(32) std::uint32_t s3_[lanes];
};

}  // namespace amppi
