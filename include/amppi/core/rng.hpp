// Counter-based random streams: the noise of a rollout is a pure function of
// (seed, update, iteration, rollout), so results do not depend on the number of threads.
#pragma once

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
  std::uint64_t seed = 0;
  std::uint64_t update = 0;
  std::uint64_t iteration = 0;
  std::uint64_t rollout = 0;

  /// The 64-bit stream identifier: the four fields chained through a bijective mixer.
  [[nodiscard]] constexpr std::uint64_t hash() const noexcept {
    return mix64(mix64(mix64(mix64(seed) ^ update) ^ iteration) ^ rollout);
  }
};

/// Standard normal numbers of one stream, drawn in blocks.
///
/// Element i of a stream is a function of (key, i) alone: a two-round 32-bit hash
/// (Wellons' lowbias32) of the counter gives the uniforms, a vectorised Box-Muller transform in
/// `float` turns pairs of them into normals. Two rounds keyed by the two halves of the stream
/// identifier keep distinct streams from overlapping. Float precision limits the tails to about
/// 5.8 sigma, which sampling-based control never misses; the speed (about a nanosecond per
/// draw) matters more because sampling dominates the solver's own cost.
class NormalStream {
 public:
  explicit NormalStream(const StreamKey& key) noexcept {
    const std::uint64_t h = key.hash();
    key_lo_ = static_cast<std::uint32_t>(h);
    key_hi_ = static_cast<std::uint32_t>(h >> 32);
  }

  /// Fills out[0, n) with the stream's elements [0, n). `scratch` must hold at least
  /// 2 * ceil(n / 2) floats; `out` is `float` so the transform vectorises.
  void fill(float* out, std::size_t n, float* scratch) const noexcept {
    const std::size_t pairs = (n + 1) / 2;
    float* u1 = scratch;          // radius uniforms, in (0, 1]
    float* u2 = scratch + pairs;  // angle uniforms, in [0, 1)
    for (std::size_t i = 0; i < pairs; ++i) {
      u1[i] = (static_cast<float>(hash(static_cast<std::uint32_t>(2 * i)) >> 8) + 1.0f) *
              0x1.0p-24f;
      u2[i] = static_cast<float>(hash(static_cast<std::uint32_t>(2 * i + 1)) >> 8) * 0x1.0p-24f;
    }
    using Array = Eigen::Array<float, Eigen::Dynamic, 1>;
    const auto m = static_cast<Eigen::Index>(pairs);
    Eigen::Map<Array> radius(u1, m);
    Eigen::Map<Array> angle(u2, m);
    radius = (-2.0f * radius.log()).sqrt();
    angle *= 2.0f * std::numbers::pi_v<float>;
    // The first half of the block takes r cos(a), the second r sin(a): the elements are i.i.d.,
    // so the layout is free, and this one keeps every operation a vectorised array expression.
    const auto rest = static_cast<Eigen::Index>(n - pairs);
    Eigen::Map<Array>(out, m) = radius * angle.cos();
    Eigen::Map<Array>(out + pairs, rest) = radius.head(rest) * angle.head(rest).sin();
  }

 private:
  [[nodiscard]] static constexpr std::uint32_t lowbias32(std::uint32_t x) noexcept {
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
  }
  [[nodiscard]] constexpr std::uint32_t hash(std::uint32_t counter) const noexcept {
    return lowbias32(lowbias32(counter + key_lo_) ^ key_hi_);
  }

  std::uint32_t key_lo_ = 0;
  std::uint32_t key_hi_ = 0;
};

}  // namespace amppi
