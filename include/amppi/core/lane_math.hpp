// Math for code written once over its scalar type (double, or Lanes<W> for W rollouts at once):
// each function does the same operations in the same order on both, so that a lane gives what
// the double gives, to the bit (in a build without fused multiply-adds; see lanes.hpp).
//
// sin, cos and wrap_angle are amppi's own (polynomials after a Cody-Waite reduction), not the
// C library's: that is what lets them vectorize and still equal their scalar form exactly. They
// are within two units in the last place of the C library's for |x| < 1e6
// (tests/core/templated_model_test.cpp measures it); beyond that the reduction loses digits.
#pragma once

#include <cmath>
#include <numbers>

#include "amppi/core/lanes.hpp"

namespace amppi {

namespace lane_math_detail {

/// f applied to every lane of x (to x itself for a double).
template <class F>
AMPPI_LANES_INLINE double each(double x, F f) noexcept {
  return f(x);
}
template <int W, class F>
AMPPI_LANES_INLINE Lanes<W> each(const Lanes<W>& x, F f) noexcept {
  return Lanes<W>::generate([&](int l) { return f(x.get(l)); });
}
/// f(a, b) lane by lane.
template <class F>
AMPPI_LANES_INLINE double each(double a, double b, F f) noexcept {
  return f(a, b);
}
template <int W, class F>
AMPPI_LANES_INLINE Lanes<W> each(const Lanes<W>& a, const Lanes<W>& b, F f) noexcept {
  return Lanes<W>::generate([&](int l) { return f(a.get(l), b.get(l)); });
}

/// The integer nearest to x (ties to even), for |x| < 2^51: adding and taking away 1.5 * 2^52
/// rounds in the current (round-to-nearest) mode, in vector registers too.
template <class T>
AMPPI_LANES_INLINE T round_to_integer(const T& x) noexcept {
  constexpr double shift = 6755399441055744.0;  // 1.5 * 2^52
  return (x + shift) - shift;
}

// pi/2 in two parts (Cody-Waite): the first has 33 significant bits, so k * first is exact
// for |k| < 2^20; the second is pi/2 - first to double precision.
inline constexpr double kHalfPiHigh = 1.57079632673412561417e+00;
inline constexpr double kHalfPiLow = 6.07710050650619224932e-11;
inline constexpr double kTwoOverPi = 6.36619772367581382433e-01;

// Taylor-like minimax coefficients of sin(r) / r - 1 and cos(r) - 1 + r^2/2 on |r| <= pi/4.
inline constexpr double kSin[6] = {-1.66666666666666324348e-01, 8.33333333332248946124e-03,
                                   -1.98412698298579493134e-04, 2.75573137070700676789e-06,
                                   -2.50507602534068634195e-08, 1.58969099521155010221e-10};
inline constexpr double kCos[6] = {4.16666666666666019037e-02,  -1.38888888888741095749e-03,
                                   2.48015872894767294178e-05,  -2.75573143513906633035e-07,
                                   2.08757232129817482790e-09,  -1.13596475577881948265e-11};

/// sin(r) for |r| <= pi/4.
template <class T>
AMPPI_LANES_INLINE T sin_kernel(const T& r) noexcept {
  const T z = r * r;
  const T p =
      kSin[0] + z * (kSin[1] + z * (kSin[2] + z * (kSin[3] + z * (kSin[4] + z * kSin[5]))));
  return r + (r * z) * p;
}
/// cos(r) for |r| <= pi/4.
template <class T>
AMPPI_LANES_INLINE T cos_kernel(const T& r) noexcept {
  const T z = r * r;
  const T p =
      kCos[0] + z * (kCos[1] + z * (kCos[2] + z * (kCos[3] + z * (kCos[4] + z * kCos[5]))));
  return (1.0 - 0.5 * z) + (z * z) * p;
}

/// The kernel value for quadrant q in {0, 1, 2, 3} of x = k pi/2 + r: sin x is s, c, -s, -c.
AMPPI_LANES_INLINE double by_quadrant(double q, double s, double c) noexcept {
  const double v = (q == 1.0 || q == 3.0) ? c : s;
  return q >= 2.0 ? -v : v;
}
template <int W>
AMPPI_LANES_INLINE Lanes<W> by_quadrant(const Lanes<W>& q, const Lanes<W>& s,
                                         const Lanes<W>& c) noexcept {
  Lanes<W> r;
  for (int i = 0; i < Lanes<W>::chunks; ++i) {
    if constexpr (lanes_detail::kVectorExtension) {
      // Vector compares and selects (a per-lane ternary stays scalar code); unary minus flips
      // the sign bit, as the double's does.
      using Chunk = typename Lanes<W>::Chunk;
      const Chunk& quadrant = q.c[i];
      const Chunk one = Lanes<W>::broadcast(1.0).c[0], two = Lanes<W>::broadcast(2.0).c[0];
      const Chunk three = Lanes<W>::broadcast(3.0).c[0];
      const Chunk v = (quadrant == one) | (quadrant == three) ? c.c[i] : s.c[i];
      r.c[i] = quadrant >= two ? -v : v;
    } else {
      for (int l = 0; l < Lanes<W>::chunk_width; ++l) {
        r.c[i][l] = by_quadrant(q.c[i][l], s.c[i][l], c.c[i][l]);
      }
    }
  }
  return r;
}

/// k - 1 where k > x, else k: a turn count rounded to nearest, made the floor.
AMPPI_LANES_INLINE double floor_from_nearest(double k, double x) noexcept {
  return k > x ? k - 1.0 : k;
}
template <int W>
AMPPI_LANES_INLINE Lanes<W> floor_from_nearest(const Lanes<W>& k, const Lanes<W>& x) noexcept {
  return select_less(x, k, k - 1.0, k);
}

/// sin(x) (quadrant_shift 0) or cos(x) (quadrant_shift 1, as sin(x + pi/2)).
template <class T>
AMPPI_LANES_INLINE T sin_or_cos(const T& x, double quadrant_shift) noexcept {
  const T k = round_to_integer(x * kTwoOverPi);
  const T r = (x - k * kHalfPiHigh) - k * kHalfPiLow;
  // (k + shift) mod 4 as a double in {0, 1, 2, 3}, exact for |k| < 2^51.
  const T q = k + quadrant_shift;
  const T quadrant = q - 4.0 * round_to_integer((q - 1.5) * 0.25);
  return by_quadrant(quadrant, sin_kernel(r), cos_kernel(r));
}

}  // namespace lane_math_detail

/// The functions of code written once, for a double and for Lanes<W>: bring each in with a
/// using-declaration in the templated step or cost (`using amppi::lane_math::sin;`), which also
/// hides the C library's ::sin there; a using-directive at global scope would make a call with
/// a double ambiguous. A namespace of their own, so that they never meet std::sin and friends
/// in code that does not ask for them.
namespace lane_math {

/// min(max(a, lo), hi), as Lanes' own clamp (which argument-dependent lookup finds for
/// lanes): NaN stays NaN.
AMPPI_LANES_INLINE double clamp(double a, double lo, double hi) noexcept {
  const double m = a < lo ? lo : a;
  return hi < m ? hi : m;
}

/// sin(x) for a double; within two ulp of std::sin for |x| < 1e6.
AMPPI_LANES_INLINE double sin(double x) noexcept { return lane_math_detail::sin_or_cos(x, 0.0); }
/// sin(x), lane by lane, each lane equal to sin(double) of it.
template <int W>
AMPPI_LANES_INLINE Lanes<W> sin(const Lanes<W>& x) noexcept {
  return lane_math_detail::sin_or_cos(x, 0.0);
}
/// cos(x) for a double; within two ulp of std::cos for |x| < 1e6.
AMPPI_LANES_INLINE double cos(double x) noexcept { return lane_math_detail::sin_or_cos(x, 1.0); }
/// cos(x), lane by lane, each lane equal to cos(double) of it.
template <int W>
AMPPI_LANES_INLINE Lanes<W> cos(const Lanes<W>& x) noexcept {
  return lane_math_detail::sin_or_cos(x, 1.0);
}

/// The angle a moved into [-pi, pi) by whole turns (gym's angle_normalize: ((a + pi) mod 2 pi) -
/// pi), for a double or lane by lane. Exact turns are subtracted for |a| < 2^20 turns.
template <class T>
AMPPI_LANES_INLINE T wrap_angle(const T& a) noexcept {
  // 2 pi in two parts, as pi/2 above (the first exact times turns below 2^20).
  constexpr double two_pi_high = 4.0 * lane_math_detail::kHalfPiHigh;
  constexpr double two_pi_low = 4.0 * lane_math_detail::kHalfPiLow;
  const T shifted = a + std::numbers::pi;
  const T v = shifted * (0.5 * std::numbers::inv_pi);
  T turns = lane_math_detail::round_to_integer(v);
  turns = lane_math_detail::floor_from_nearest(turns, v);
  return ((shifted - turns * two_pi_high) - turns * two_pi_low) - std::numbers::pi;
}

/// The square root (std::sqrt, correctly rounded), for a double.
AMPPI_LANES_INLINE double sqrt(double x) noexcept { return std::sqrt(x); }
/// The square root, lane by lane.
template <int W>
AMPPI_LANES_INLINE Lanes<W> sqrt(const Lanes<W>& x) noexcept {
  return lane_math_detail::each(x, [](double v) { return std::sqrt(v); });
}
/// |x| (std::fabs: the sign bit cleared, so |-0| = +0), for a double.
AMPPI_LANES_INLINE double abs(double x) noexcept { return std::fabs(x); }
/// |x|, lane by lane.
template <int W>
AMPPI_LANES_INLINE Lanes<W> abs(const Lanes<W>& x) noexcept {
  return lane_math_detail::each(x, [](double v) { return std::fabs(v); });
}
/// The smaller of a and b (a when either is NaN), for doubles or lane by lane.
AMPPI_LANES_INLINE double min(double a, double b) noexcept { return b < a ? b : a; }
/// The smaller, lane by lane.
template <int W>
AMPPI_LANES_INLINE Lanes<W> min(const Lanes<W>& a, const Lanes<W>& b) noexcept {
  return select_less(b, a, b, a);
}
/// The larger of a and b (a when either is NaN), for doubles or lane by lane.
AMPPI_LANES_INLINE double max(double a, double b) noexcept { return a < b ? b : a; }
/// The larger, lane by lane.
template <int W>
AMPPI_LANES_INLINE Lanes<W> max(const Lanes<W>& a, const Lanes<W>& b) noexcept {
  return select_less(a, b, b, a);
}

}  // namespace lane_math
}  // namespace amppi
