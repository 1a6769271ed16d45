// Lanes<W>: W doubles operated on together, lane by lane, for models that step W rollouts at once
// (SIMD across rollouts). Plain loops over a fixed W, which the compiler turns into vector
// instructions (SSE2: two lanes per instruction, AVX2: four); no intrinsics, so it is portable.
#pragma once

#include <cstddef>

#include "amppi/core/target_clones.hpp"

// Forces inlining of the small lane operations: a model step is hundreds of them, and only
// inlined do they stay in vector registers (called, each one loads and stores its operands).
#if defined(__GNUC__) || defined(__clang__)
#define AMPPI_LANES_INLINE [[gnu::always_inline]] inline
#else
#define AMPPI_LANES_INLINE inline
#endif

namespace amppi {

namespace lanes_detail {
/// Doubles per chunk: one vector register's worth, four where the code runs as AVX (built for
/// it, or the AVX2 clones of AMPPI_TARGET_CLONES), else two (SSE2, NEON). A wider Lanes is an
/// array of such chunks, not one wide vector: GCC 12 turns a compare or select on a vector wider
/// than the target's registers into one scalar operation per lane, and keeps such a vector in
/// memory between operations, while register-sized chunks stay in registers (and two chunks
/// are two independent chains, which hides the latency of a long polynomial). Measured on the
/// pendulum's rollouts (8 lanes, AVX2 clone): 155 us per 1000 rollouts as one 8-wide vector,
/// 60 us as two 4-wide chunks; an SSE2-only build: 145 us as one vector, 97 us as four 2-wide.
#if defined(__AVX__) || AMPPI_AVX2_CLONES
inline constexpr int kChunkWidth = 4;
#else
inline constexpr int kChunkWidth = 2;
#endif
#if defined(__GNUC__) || defined(__clang__)
/// GCC/Clang vector extension: the compiler keeps it in vector registers (two SSE2 or one AVX2
/// register for four doubles) and splits it as the target needs.
template <int W>
struct Chunk {
  using type __attribute__((vector_size(W * sizeof(double)))) = double;
};
inline constexpr bool kVectorExtension = true;
#else
template <int W>
struct Chunk {
  struct type {
    double v[W];
    double& operator[](int l) { return v[l]; }
    double operator[](int l) const { return v[l]; }
  };
};
inline constexpr bool kVectorExtension = false;
#endif
}  // namespace lanes_detail

/// W independent doubles. Every operation acts lane by lane, so lane l of a result depends only
/// on lane l of the operands: a lane computes exactly what the scalar code would, whichever
/// lanes it shares a batch with. W must be a power of two (a vector-extension requirement).
template <int W>
struct Lanes {
  static_assert(W >= 1 && (W & (W - 1)) == 0, "amppi::Lanes: W must be a power of two");
  static constexpr int width = W;  ///< Number of lanes.
  /// Lanes per chunk (lanes_detail::kChunkWidth, or W when fewer).
  static constexpr int chunk_width = W < lanes_detail::kChunkWidth ? W : lanes_detail::kChunkWidth;
  static constexpr int chunks = W / chunk_width;  ///< Number of chunks.
  /// One chunk's storage: chunk_width doubles, a vector where the compiler has vector types.
  using Chunk = typename lanes_detail::Chunk<chunk_width>::type;
  Chunk c[chunks];  ///< The lanes: lane l is c[l / chunk_width][l % chunk_width].

// Lane writes into a Lanes not yet written whole: GCC 12 takes each for a read of the rest of
// its vector and warns (-Wmaybe-uninitialized) at the caller; writing the lanes into r is also
// what lets it emit one broadcast (a zeroed vector filled in made the free-flight step 10 %
// slower), so the warning is silenced for broadcast, generate and set, not worked around.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
  /// All lanes set to x.
  AMPPI_LANES_INLINE static Lanes broadcast(double x) noexcept {
    Lanes r;
    for (int i = 0; i < chunks; ++i) {
      for (int l = 0; l < chunk_width; ++l) r.c[i][l] = x;
    }
    return r;
  }
  /// Lane l set to f(l), for every lane.
  template <class F>
  AMPPI_LANES_INLINE static Lanes generate(F f) noexcept(noexcept(f(0))) {
    Lanes r;
    for (int i = 0; i < chunks; ++i) {
      for (int l = 0; l < chunk_width; ++l) r.c[i][l] = f(i * chunk_width + l);
    }
    return r;
  }
  /// Lane l.
  AMPPI_LANES_INLINE double get(int l) const noexcept {
    return c[l / chunk_width][l % chunk_width];
  }
  /// Sets lane l.
  AMPPI_LANES_INLINE void set(int l, double x) noexcept { c[l / chunk_width][l % chunk_width] = x; }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#define AMPPI_LANES_BINARY(op)                                                          \
  AMPPI_LANES_INLINE friend Lanes operator op(const Lanes& a, const Lanes& b) noexcept { \
    Lanes r;                                                                            \
    for (int i = 0; i < chunks; ++i) {                                                  \
      if constexpr (lanes_detail::kVectorExtension) {                                   \
        r.c[i] = a.c[i] op b.c[i];                                                      \
      } else {                                                                          \
        for (int l = 0; l < chunk_width; ++l) r.c[i][l] = a.c[i][l] op b.c[i][l];       \
      }                                                                                 \
    }                                                                                   \
    return r;                                                                           \
  }                                                                                     \
  AMPPI_LANES_INLINE friend Lanes operator op(const Lanes& a, double b) noexcept {      \
    return a op broadcast(b);                                                           \
  }                                                                                     \
  AMPPI_LANES_INLINE friend Lanes operator op(double a, const Lanes& b) noexcept {      \
    return broadcast(a) op b;                                                           \
  }
  AMPPI_LANES_BINARY(+)
  AMPPI_LANES_BINARY(-)
  AMPPI_LANES_BINARY(*)
  AMPPI_LANES_BINARY(/)  // IEEE division: the scalar's quotient in every lane
#undef AMPPI_LANES_BINARY

  /// -a, lane by lane.
  AMPPI_LANES_INLINE friend Lanes operator-(const Lanes& a) noexcept { return 0.0 - a; }
  /// *this = *this + b.
  AMPPI_LANES_INLINE Lanes& operator+=(const Lanes& b) noexcept { return *this = *this + b; }
  /// *this = *this - b.
  AMPPI_LANES_INLINE Lanes& operator-=(const Lanes& b) noexcept { return *this = *this - b; }

  /// Lane-wise `a < b ? x : y`.
  AMPPI_LANES_INLINE friend Lanes select_less(const Lanes& a, const Lanes& b, const Lanes& x,
                                              const Lanes& y) noexcept {
    Lanes r;
    for (int i = 0; i < chunks; ++i) {
      if constexpr (lanes_detail::kVectorExtension) {
        // A vector compare and select: a per-lane ternary stays scalar code (GCC 12).
        r.c[i] = a.c[i] < b.c[i] ? x.c[i] : y.c[i];
      } else {
        for (int l = 0; l < chunk_width; ++l) {
          r.c[i][l] = a.c[i][l] < b.c[i][l] ? x.c[i][l] : y.c[i][l];
        }
      }
    }
    return r;
  }
  /// Lane-wise min(max(a, lo), hi), as Eigen's cwiseMax(lo).cwiseMin(hi) on a scalar: NaN stays
  /// NaN.
  AMPPI_LANES_INLINE friend Lanes clamp(const Lanes& a, double lo, double hi) noexcept {
    const Lanes low = broadcast(lo), high = broadcast(hi);
    const Lanes m = select_less(a, low, low, a);
    return select_less(high, m, high, m);
  }
  /// Whether any lane is >= x.
  AMPPI_LANES_INLINE friend bool any_at_least(const Lanes& a, double x) noexcept {
    bool any = false;
    for (int l = 0; l < W; ++l) any |= a.get(l) >= x;
    return any;
  }
};

}  // namespace amppi
