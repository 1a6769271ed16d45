// Vec3<T> and Mat3<T>: a 3-vector and a 3x3 matrix over a scalar type T (double, or Lanes<W> for
// W rollouts at once), for equations written once and run both ways. The rigid body (eqs. 1-4),
// the impedance law (eq. 10), the reference integrator (eqs. 12-13), so3::exp and the pose and
// twist costs (eq. 17) are templates on them: the scalar classes call them with T = double,
// FreeFlightModel::Batch with T = Lanes<4>.
//
// Every operation is written out element by element in one fixed order, the order the scalar
// code has always had (that of Eigen's +, -, cross() and squaredNorm() on a 3-vector): a lane of
// a Lanes<W> result is the double result to the bit, in a build without fused multiply-adds.
// Written out, too, because Eigen's generic small-product kernels mix packet and scalar stores,
// so that a product feeding the next one in a dependency chain (one controller period into the
// next) stalls on store-to-load forwarding: measured 12-26 ns latency for R * E or R * v against
// 3 ns for these forms (x86-64, GCC 12, -O3).
//
// The operations take mixed operands where that is natural (a Mat3<double> goal times a
// Mat3<Lanes<W>> attitude, a double times a Vec3<Lanes<W>>): a double operand acts as if
// broadcast to every lane, which rounds exactly as the double itself.
#pragma once

#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "amppi/core/lanes.hpp"

namespace amppi {

namespace small_geometry_detail {
template <class T>
inline constexpr bool is_scalar = std::is_same_v<T, double>;
template <int W>
inline constexpr bool is_scalar<Lanes<W>> = true;
}  // namespace small_geometry_detail

/// What Vec3 and Mat3 are over: double, or Lanes<W>.
template <class T>
concept GeometryScalar = small_geometry_detail::is_scalar<std::remove_cvref_t<T>>;

/// A 3-vector of T.
template <class T>
struct Vec3 {
  T x;  ///< Entry 0.
  T y;  ///< Entry 1.
  T z;  ///< Entry 2.
};

/// A 3x3 matrix of T, stored column by column as Eigen's: a(i, j) is entry (i, j). (Eigen's
/// layout lets the compiler pair the scalar path's operations into SSE2 instructions as it did
/// for Eigen's matrices, and makes the conversions plain copies.)
template <class T>
struct Mat3 {
  T entries[9];  ///< Entry (i, j) is entries[3 j + i].
  /// Entry (i, j).
  AMPPI_LANES_INLINE T& operator()(int i, int j) { return entries[3 * j + i]; }
  /// Entry (i, j).
  AMPPI_LANES_INLINE const T& operator()(int i, int j) const { return entries[3 * j + i]; }
};

/// A 6-vector of T as two 3-vectors, [linear; angular]: a twist [v; omega], a wrench
/// [force; torque]. Its six entries lie in a row, as in an Eigen 6-vector.
template <class T>
struct Vec6 {
  Vec3<T> linear;   ///< Entries 0-2.
  Vec3<T> angular;  ///< Entries 3-5.
};

/// Entry i of a (0 x, 1 y, 2 z).
template <class T>
AMPPI_LANES_INLINE T& at(Vec3<T>& a, int i) {
  return i == 0 ? a.x : (i == 1 ? a.y : a.z);
}
/// Entry i of a (0 x, 1 y, 2 z).
template <class T>
AMPPI_LANES_INLINE const T& at(const Vec3<T>& a, int i) {
  return i == 0 ? a.x : (i == 1 ? a.y : a.z);
}
/// Entry i of a (0-2 linear, 3-5 angular).
template <class T>
AMPPI_LANES_INLINE T& at(Vec6<T>& a, int i) {
  return i < 3 ? at(a.linear, i) : at(a.angular, i - 3);
}
/// Entry i of a (0-2 linear, 3-5 angular).
template <class T>
AMPPI_LANES_INLINE const T& at(const Vec6<T>& a, int i) {
  return i < 3 ? at(a.linear, i) : at(a.angular, i - 3);
}

/// f(0), f(1), ..., f(N - 1), each index a std::integral_constant<int, i>: a loop over the
/// entries whose at(v, i) the compiler resolves to a member even where it would not unroll.
template <int N, class F>
AMPPI_LANES_INLINE void for_each_index(F&& f) {
  [&]<int... I>(std::integer_sequence<int, I...>) {
    (f(std::integral_constant<int, I>{}), ...);
  }(std::make_integer_sequence<int, N>{});
}

/// The type of a op b for scalars A, B (Lanes<W> when either is).
template <class A, class B>
using GeometryResult = decltype(std::declval<const A&>() * std::declval<const B&>());

/// a + b, componentwise.
template <class A, class B>
AMPPI_LANES_INLINE Vec3<GeometryResult<A, B>> operator+(const Vec3<A>& a, const Vec3<B>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
/// a - b, componentwise.
template <class A, class B>
AMPPI_LANES_INLINE Vec3<GeometryResult<A, B>> operator-(const Vec3<A>& a, const Vec3<B>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
/// s a, componentwise (s a double or a T).
template <GeometryScalar S, class T>
AMPPI_LANES_INLINE Vec3<GeometryResult<S, T>> operator*(const S& s, const Vec3<T>& a) {
  return {s * a.x, s * a.y, s * a.z};
}
/// d .* a, as Eigen's cwiseProduct (d typically a constant Vec3<double>: a diagonal matrix).
template <class A, class B>
AMPPI_LANES_INLINE Vec3<GeometryResult<A, B>> cwise_product(const Vec3<A>& d, const Vec3<B>& a) {
  return {d.x * a.x, d.y * a.y, d.z * a.z};
}
/// |a|^2, summed (x^2 + y^2) + z^2 as Eigen's squaredNorm() sums a 3-vector.
template <class T>
AMPPI_LANES_INLINE T squared_norm(const Vec3<T>& a) {
  return a.x * a.x + a.y * a.y + a.z * a.z;
}
/// a x b, as Eigen's cross().
template <class A, class B>
AMPPI_LANES_INLINE Vec3<GeometryResult<A, B>> cross(const Vec3<A>& a, const Vec3<B>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
/// Row i of a, as a vector (row 2 of R_B is R_B^T z_W).
template <class T>
AMPPI_LANES_INLINE Vec3<T> row(const Mat3<T>& a, int i) {
  return {a(i, 0), a(i, 1), a(i, 2)};
}
/// a b, entry (i, j) summed (a_i0 b_0j + a_i1 b_1j) + a_i2 b_2j.
template <class A, class B>
AMPPI_LANES_INLINE Mat3<GeometryResult<A, B>> mul(const Mat3<A>& a, const Mat3<B>& b) {
  Mat3<GeometryResult<A, B>> c;
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      c(i, j) = a(i, 0) * b(0, j) + a(i, 1) * b(1, j) + a(i, 2) * b(2, j);
    }
  }
  return c;
}
/// a^T b, entry (i, j) summed (a_0i b_0j + a_1i b_1j) + a_2i b_2j.
template <class A, class B>
AMPPI_LANES_INLINE Mat3<GeometryResult<A, B>> transpose_mul(const Mat3<A>& a, const Mat3<B>& b) {
  Mat3<GeometryResult<A, B>> c;
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      c(i, j) = a(0, i) * b(0, j) + a(1, i) * b(1, j) + a(2, i) * b(2, j);
    }
  }
  return c;
}
/// a v, component i summed (a_i0 v_x + a_i1 v_y) + a_i2 v_z.
template <class A, class B>
AMPPI_LANES_INLINE Vec3<GeometryResult<A, B>> mul(const Mat3<A>& a, const Vec3<B>& v) {
  return {a(0, 0) * v.x + a(0, 1) * v.y + a(0, 2) * v.z,
          a(1, 0) * v.x + a(1, 1) * v.y + a(1, 2) * v.z,
          a(2, 0) * v.x + a(2, 1) * v.y + a(2, 2) * v.z};
}
/// a^T v, component i summed (a_0i v_x + a_1i v_y) + a_2i v_z.
template <class A, class B>
AMPPI_LANES_INLINE Vec3<GeometryResult<A, B>> transpose_mul(const Mat3<A>& a, const Vec3<B>& v) {
  return {a(0, 0) * v.x + a(1, 0) * v.y + a(2, 0) * v.z,
          a(0, 1) * v.x + a(1, 1) * v.y + a(2, 1) * v.z,
          a(0, 2) * v.x + a(1, 2) * v.y + a(2, 2) * v.z};
}
/// (M - M^T)^vee / 2, the vee of a's skew-symmetric part (so3::vee).
template <class T>
AMPPI_LANES_INLINE Vec3<T> vee(const Mat3<T>& a) {
  return {0.5 * (a(2, 1) - a(1, 2)), 0.5 * (a(0, 2) - a(2, 0)),
          0.5 * (a(1, 0) - a(0, 1))};
}

/// e as a Vec3<double>.
AMPPI_LANES_INLINE Vec3<double> vec3(const Eigen::Vector3d& e) { return {e.x(), e.y(), e.z()}; }
/// e as a Mat3<double>.
AMPPI_LANES_INLINE Mat3<double> mat3(const Eigen::Matrix3d& e) {
  Mat3<double> a;
  for (int k = 0; k < 9; ++k) a.entries[k] = e.data()[k];
  return a;
}
/// a as an Eigen vector.
AMPPI_LANES_INLINE Eigen::Vector3d to_eigen(const Vec3<double>& a) { return {a.x, a.y, a.z}; }
/// a as an Eigen matrix.
AMPPI_LANES_INLINE Eigen::Matrix3d to_eigen(const Mat3<double>& a) {
  Eigen::Matrix3d e;
  for (int k = 0; k < 9; ++k) e.data()[k] = a.entries[k];
  return e;
}

/// e as a Vec6<double>.
AMPPI_LANES_INLINE Vec6<double> vec6(const Eigen::Matrix<double, 6, 1>& e) {
  return {{e[0], e[1], e[2]}, {e[3], e[4], e[5]}};
}
/// a as an Eigen vector.
AMPPI_LANES_INLINE Eigen::Matrix<double, 6, 1> to_eigen(const Vec6<double>& a) {
  Eigen::Matrix<double, 6, 1> e;
  e << a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z;
  return e;
}

/// Sets lane l of v to e.
template <int W>
AMPPI_LANES_INLINE void set_lane(Vec3<Lanes<W>>& v, int l, const Eigen::Vector3d& e) {
  v.x.set(l, e.x());
  v.y.set(l, e.y());
  v.z.set(l, e.z());
}
/// Sets lane l of a to e.
template <int W>
AMPPI_LANES_INLINE void set_lane(Mat3<Lanes<W>>& a, int l, const Eigen::Matrix3d& e) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) a(i, j).set(l, e(i, j));
  }
}
/// Sets lane l of v to e.
template <int W>
AMPPI_LANES_INLINE void set_lane(Vec6<Lanes<W>>& v, int l, const Eigen::Matrix<double, 6, 1>& e) {
  for (int i = 0; i < 6; ++i) at(v, i).set(l, e[i]);
}
/// Lane l of v.
template <int W>
AMPPI_LANES_INLINE Eigen::Matrix<double, 6, 1> get_lane(const Vec6<Lanes<W>>& v, int l) {
  Eigen::Matrix<double, 6, 1> e;
  for (int i = 0; i < 6; ++i) e[i] = at(v, i).get(l);
  return e;
}
/// Lane l of v.
template <int W>
AMPPI_LANES_INLINE Eigen::Vector3d get_lane(const Vec3<Lanes<W>>& v, int l) {
  return {v.x.get(l), v.y.get(l), v.z.get(l)};
}
/// Lane l of a.
template <int W>
AMPPI_LANES_INLINE Eigen::Matrix3d get_lane(const Mat3<Lanes<W>>& a, int l) {
  Eigen::Matrix3d e;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) e(i, j) = a(i, j).get(l);
  }
  return e;
}

}  // namespace amppi
