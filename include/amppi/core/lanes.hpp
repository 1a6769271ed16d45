// Lanes<W>: W doubles operated on together, lane by lane, for models that step W rollouts at once
// (SIMD across rollouts). Plain loops over a fixed W, which the compiler turns into vector
// instructions (SSE2: two lanes per instruction, AVX2: four); no intrinsics, so it is portable.
#pragma once

#include <cstddef>

// Forces inlining of the small lane operations: a model step is hundreds of them, and only
// inlined do they stay in vector registers (called, each one loads and stores its operands).
#if defined(__GNUC__) || defined(__clang__)
#define AMPPI_LANES_INLINE [[gnu::always_inline]] inline
#else
#define AMPPI_LANES_INLINE inline
#endif

namespace amppi {

namespace lanes_detail {
#if defined(__GNUC__) || defined(__clang__)
/// GCC/Clang vector extension: the compiler keeps it in vector registers (two SSE2 or one AVX2
/// register for W = 4) and splits it as the target needs.
template <int W>
struct Storage {
  using type __attribute__((vector_size(W * sizeof(double)))) = double;
};
inline constexpr bool kVectorExtension = true;
#else
template <int W>
struct Storage {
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
  using Storage = typename lanes_detail::Storage<W>::type;  ///< The W doubles' storage.
  Storage v;  ///< The lanes.

  /// All lanes set to x.
  AMPPI_LANES_INLINE static Lanes broadcast(double x) noexcept {
    Lanes r;
    for (int l = 0; l < W; ++l) r.v[l] = x;
    return r;
  }
  /// Lane l.
  AMPPI_LANES_INLINE double get(int l) const noexcept { return v[l]; }
  /// Sets lane l.
  AMPPI_LANES_INLINE void set(int l, double x) noexcept { v[l] = x; }

#define AMPPI_LANES_BINARY(op)                                                          \
  AMPPI_LANES_INLINE friend Lanes operator op(const Lanes& a, const Lanes& b) noexcept { \
    Lanes r;                                                                            \
    if constexpr (lanes_detail::kVectorExtension) {                                     \
      r.v = a.v op b.v;                                                                 \
    } else {                                                                            \
      for (int l = 0; l < W; ++l) r.v[l] = a.v[l] op b.v[l];                            \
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
#undef AMPPI_LANES_BINARY

  /// -a, lane by lane.
  AMPPI_LANES_INLINE friend Lanes operator-(const Lanes& a) noexcept { return 0.0 - a; }
  /// *this = *this + b.
  AMPPI_LANES_INLINE Lanes& operator+=(const Lanes& b) noexcept { return *this = *this + b; }
  /// *this = *this - b.
  AMPPI_LANES_INLINE Lanes& operator-=(const Lanes& b) noexcept { return *this = *this - b; }

  /// Lane-wise min(max(a, lo), hi), as Eigen's cwiseMax(lo).cwiseMin(hi) on a scalar.
  AMPPI_LANES_INLINE friend Lanes clamp(const Lanes& a, double lo, double hi) noexcept {
    Lanes r;
    for (int l = 0; l < W; ++l) {
      const double m = a.v[l] < lo ? lo : a.v[l];
      r.v[l] = hi < m ? hi : m;
    }
    return r;
  }
  /// Whether any lane is >= x.
  AMPPI_LANES_INLINE friend bool any_at_least(const Lanes& a, double x) noexcept {
    bool any = false;
    for (int l = 0; l < W; ++l) any |= a.v[l] >= x;
    return any;
  }
};

}  // namespace amppi
