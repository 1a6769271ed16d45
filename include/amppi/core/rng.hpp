// Counter-based random streams: the noise of a rollout is a pure function of
// (seed, update, iteration, rollout), so results do not depend on the number of threads.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>

#include <Eigen/Core>

namespace amppi {

/// SplitMix64's finaliser: a bijective 64-bit mixer (Steele, Lea, Flood 2014).
[[nodiscard]] constexpr std::uint64_t mix64(std::uint64_t z) noexcept {
  z += 0x9E3779B97F4A7C15ULL;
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

/// Standard normal numbers of one stream, drawn in blocks.
///
/// The stream identifier seeds eight xoshiro128+ generators (Blackman and Vigna), one per
/// lane, through SplitMix64; the lanes step together, so the integer part is plain shifts,
/// xors and adds that the compiler vectorises even for baseline SSE2. Pairs of uniforms become
/// normals by the Box-Muller transform in `float`, with sin and cos from a polynomial (error
/// below 2e-6, far under any sampling error) instead of a library call with full range
/// reduction. Float limits the tails to about 5.8 sigma, which sampling-based control never
/// misses; speed (about a nanosecond per draw) matters more because sampling dominates the
/// solver's own cost. Element i depends only on (key, i): streams never depend on threads.
class NormalStream {
 public:
  static constexpr std::size_t lanes = 8;  ///< Generators stepped together.

  /// Seeds the lanes from key.hash(); equal keys give equal streams.
  explicit NormalStream(const StreamKey& key) noexcept {
    std::uint64_t z = key.hash();
    for (std::size_t lane = 0; lane < lanes; ++lane) {
      const std::uint64_t a = mix64(z += 0x9E3779B97F4A7C15ULL);
      const std::uint64_t b = mix64(z += 0x9E3779B97F4A7C15ULL);
      s0_[lane] = static_cast<std::uint32_t>(a);
      s1_[lane] = static_cast<std::uint32_t>(a >> 32);
      s2_[lane] = static_cast<std::uint32_t>(b);
      s3_[lane] = static_cast<std::uint32_t>(b >> 32) | 1U;  // never the all-zero state
    }
  }

  /// Writes the stream's next n elements to out[0, n). Blocks of 16: the first 8 elements of a
  /// block are r cos(2h), the next 8 r sin(2h) of the same 8 pairs (the elements are i.i.d., so
  /// the layout is free, and this one keeps everything in fixed-size array expressions).
  void fill(float* out, std::size_t n) noexcept {
    using Block = Eigen::Array<float, lanes, 1>;
    for (std::size_t begin = 0; begin < n; begin += 2 * lanes) {
      Block radius, h;
      next(radius.data(), 1.0f, 0.0f);  // in (0, 1]
      next(h.data(), 0.0f, -0.5f);      // in [-0.5, 0.5)
      radius = (-2.0f * radius.log()).sqrt();
      // The angle is 2h with h = pi u in [-pi/2, pi/2): Taylor polynomials of sin h and cos h
      // to degree 9 and 10, then the double-angle formulas.
      h *= std::numbers::pi_v<float>;
      const Block h2 = h * h;
      const Block sin_h =
          h * (1.0f + h2 * (-1.0f / 6 + h2 * (1.0f / 120 + h2 * (-1.0f / 5040 +
                                                                 h2 * (1.0f / 362880)))));
      const Block cos_h =
          1.0f + h2 * (-0.5f + h2 * (1.0f / 24 + h2 * (-1.0f / 720 +
                                                       h2 * (1.0f / 40320 -
                                                             h2 * (1.0f / 3628800)))));
      Block pair[2];
      pair[0] = radius * (cos_h * cos_h - sin_h * sin_h);
      pair[1] = 2.0f * radius * sin_h * cos_h;
      const std::size_t count = std::min(n - begin, 2 * lanes);
      if (count == 2 * lanes) {
        Eigen::Map<Block>(out + begin) = pair[0];
        Eigen::Map<Block>(out + begin + lanes) = pair[1];
      } else {
        for (std::size_t i = 0; i < count; ++i) out[begin + i] = pair[i / lanes][i % lanes];
      }
    }
  }

 private:
  /// One step of the eight xoshiro128+ lanes, as floats: (top 24 bits + offset) * 2^-24 + shift.
  void next(float* out, float offset, float shift) noexcept {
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
