// SO(3) for the control layer: hat/vee, Exp/Log (accurate near 0 and near pi), their Jacobians,
// quaternion conversion, the exact attitude step under a body rate, and the attitude error of eq.
// (9).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <numbers>

#include "amppi/core/lane_math.hpp"
#include "amppi/core/lanes.hpp"
#include "amppi/lie/small_geometry.hpp"

namespace amppi::so3 {

/// [w]_x: the skew-symmetric matrix with [w]_x a = w x a (paper, footnote 1).
inline Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0.0, -w.z(), w.y(),  //
      w.z(), 0.0, -w.x(),   //
      -w.y(), w.x(), 0.0;
  return m;
}

/// (.)^vee, the inverse of hat. For a matrix that is not exactly skew it returns the vee of its
/// skew-symmetric part, (M - M^T)^vee / 2, which is what eq. (9) and Log need.
inline Eigen::Vector3d vee(const Eigen::Matrix3d& m) {
  return 0.5 * Eigen::Vector3d(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1));
}

namespace detail {

/// Below this squared angle the Rodrigues coefficients come from their Taylor series; the
/// truncation error there is below 1e-17, so the series is exact to double precision and avoids
/// the trigonometric calls on the hot path (controller substeps turn by ~1e-2 rad).
inline constexpr double kSeriesAngleSquared = 1e-2;

/// sin(t)/t and (1 - cos t)/t^2 as functions of x = t^2.
struct RodriguesCoefficients {
  double a;  ///< sin(t) / t
  double b;  ///< (1 - cos t) / t^2
};

/// The series of the coefficients a and b, for x < kSeriesAngleSquared, on a double or lane by
/// lane. Estrin's scheme with multiplications only: a short dependency chain (the attitude
/// update of one controller period waits on it) and no division (~10x a multiplication).
template <class T>
AMPPI_LANES_INLINE void rodrigues_series(const T& x, T& a, T& b) {
  const T x2 = x * x;
  const T x4 = x2 * x2;
  a = (1.0 - x * (1.0 / 6.0)) + x2 * ((1.0 / 120.0) - x * (1.0 / 5040.0)) + x4 * (1.0 / 362880.0);
  b = (0.5 - x * (1.0 / 24.0)) + x2 * ((1.0 / 720.0) - x * (1.0 / 40320.0)) +
      x4 * (1.0 / 3628800.0);
}

/// The coefficients at x: the series below kSeriesAngleSquared, the trigonometric form above.
inline RodriguesCoefficients rodrigues(double x) {
  RodriguesCoefficients c;
  if (x < kSeriesAngleSquared) {
    rodrigues_series(x, c.a, c.b);
    return c;
  }
  const double t = std::sqrt(x);
  const double s = std::sin(0.5 * t);
  const double cos_half = std::cos(0.5 * t);
  // 1 - cos t = 2 sin^2(t/2) has no cancellation, unlike the textbook form.
  c.a = 2.0 * s * cos_half / t;
  c.b = 2.0 * s * s / x;
  return c;
}

/// rodrigues(x) into a and b.
AMPPI_LANES_INLINE void rodrigues(double x, double& a, double& b) {
  const RodriguesCoefficients c = rodrigues(x);
  a = c.a;
  b = c.b;
}

/// rodrigues() lane by lane into a and b: the series for every lane (vector instructions), then
/// the double's rodrigues() for a lane that is not below the series' range (the double's branch,
/// NaN included), so that each lane is rodrigues() of it to the bit.
template <int W>
AMPPI_LANES_INLINE void rodrigues(const Lanes<W>& x, Lanes<W>& a, Lanes<W>& b) {
  rodrigues_series(x, a, b);
  bool any_beyond = false;
  for (int l = 0; l < W; ++l) any_beyond |= !(x.get(l) < kSeriesAngleSquared);
  if (any_beyond) {
    for (int l = 0; l < W; ++l) {
      if (!(x.get(l) < kSeriesAngleSquared)) {
        const RodriguesCoefficients c = rodrigues(x.get(l));
        a.set(l, c.a);
        b.set(l, c.b);
      }
    }
  }
}

}  // namespace detail

/// Exp: so(3) -> SO(3), Rodrigues' formula R = I + a [phi]_x + b [phi]_x^2 written without
/// forming the matrix square ([phi]_x^2 = phi phi^T - |phi|^2 I), for phi of double or of
/// Lanes<W> (each lane Exp of its own phi, to the bit). Exact to rounding at any angle.
template <GeometryScalar T>
AMPPI_LANES_INLINE Mat3<T> exp(const Vec3<T>& phi) {
  const T x = squared_norm(phi);
  T a, b;
  detail::rodrigues(x, a, b);
  const T d = 1.0 - b * x;
  const Vec3<T> as = a * phi;
  const Vec3<T> bp = b * phi;
  Mat3<T> r;
  r(0, 0) = d + bp.x * phi.x;
  r(1, 1) = d + bp.y * phi.y;
  r(2, 2) = d + bp.z * phi.z;
  r(0, 1) = bp.x * phi.y - as.z;
  r(1, 0) = bp.x * phi.y + as.z;
  r(0, 2) = bp.x * phi.z + as.y;
  r(2, 0) = bp.x * phi.z - as.y;
  r(1, 2) = bp.y * phi.z - as.x;
  r(2, 1) = bp.y * phi.z + as.x;
  return r;
}

/// Exp for an Eigen vector: exp(Vec3<double>).
inline Eigen::Matrix3d exp(const Eigen::Vector3d& phi) { return to_eigen(exp(vec3(phi))); }

/// Log: SO(3) -> so(3) as a rotation vector with angle in [0, pi]. The angle comes from
/// atan2(sin, cos), accurate everywhere; near pi, where the skew part vanishes, the axis is taken
/// from the symmetric part R + R^T = 2 cos(t) I + 2 (1 - cos t) n n^T instead. At exactly pi the
/// sign of the axis is arbitrary (both are correct).
inline Eigen::Vector3d log(const Eigen::Matrix3d& r) {
  const Eigen::Vector3d s = vee(r);  // sin(t) n
  const double sin_t = s.norm();
  const double cos_t = 0.5 * (r.trace() - 1.0);
  const double t = std::atan2(sin_t, cos_t);
  if (cos_t > -0.7) {
    // t / sin(t): the rounding of sin_t cancels between t = atan2(sin_t, .) and sin_t, so the
    // quotient is accurate for any t > 0; its series only avoids 0/0 at the identity.
    const double x = t * t;
    const double k = x < 1e-6 ? 1.0 + x * (1.0 / 6.0 + x * (7.0 / 360.0)) : t / sin_t;
    return k * s;
  }
  // Near pi: n n^T = (R + R^T - 2 cos(t) I) / (2 (1 - cos t)); take the largest diagonal entry.
  const Eigen::Matrix3d b =
      (0.5 * (r + r.transpose()) - cos_t * Eigen::Matrix3d::Identity()) / (1.0 - cos_t);
  Eigen::Index i = 0;
  b.diagonal().maxCoeff(&i);
  Eigen::Vector3d n = b.col(i) / std::sqrt(b(i, i));
  n.normalize();
  if (n.dot(s) < 0.0) n = -n;
  return t * n;
}

/// Right Jacobian J_r(phi): Exp(phi + d) = Exp(phi) Exp(J_r(phi) d) + O(|d|^2).
inline Eigen::Matrix3d right_jacobian(const Eigen::Vector3d& phi) {
  const double x = phi.squaredNorm();
  const auto [a, b] = detail::rodrigues(x);
  // c = (t - sin t) / t^3 = (1 - a) / x; (1 - a) cancels for small t, so below t = 0.5 use the
  // series sum_k (-1)^k x^k / (2k + 3)! (truncation < 2e-16 relative there).
  const double c =
      x < 0.25
          ? 1.0 / 6.0 + x * (-1.0 / 120.0 +
                             x * (1.0 / 5040.0 +
                                  x * (-1.0 / 362880.0 +
                                       x * (1.0 / 39916800.0 + x * (-1.0 / 6227020800.0 +
                                                                    x * (1.0 / 1307674368000.0))))))
          : (1.0 - a) / x;
  const Eigen::Matrix3d w = hat(phi);
  return Eigen::Matrix3d::Identity() - b * w + c * w * w;
}

/// Left Jacobian J_l(phi) = J_r(-phi): Exp(phi + d) = Exp(J_l(phi) d) Exp(phi) + O(|d|^2).
inline Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& phi) { return right_jacobian(-phi); }

/// Inverse right Jacobian: Log(R Exp(d)) = Log(R) + J_r^{-1}(Log R) d + O(|d|^2); singular at
/// |phi| = 2 pi only, so well defined on the Log's range [0, pi].
inline Eigen::Matrix3d right_jacobian_inverse(const Eigen::Vector3d& phi) {
  const double x = phi.squaredNorm();
  // e = 1/t^2 - (1 + cos t) / (2 t sin t) = 1/t^2 - cot(t/2) / (2 t). The closed form cancels
  // for small t, so below t = 0.2 use the series from cot's (truncation < 1e-15 relative).
  double e;
  if (x < 0.04) {
    e = 1.0 / 12.0 +
        x * (1.0 / 720.0 + x * (1.0 / 30240.0 + x * (1.0 / 1209600.0 + x * (1.0 / 47900160.0))));
  } else {
    const double t = std::sqrt(x);
    e = 1.0 / x - std::cos(0.5 * t) / (2.0 * t * std::sin(0.5 * t));
  }
  const Eigen::Matrix3d w = hat(phi);
  return Eigen::Matrix3d::Identity() + 0.5 * w + e * w * w;
}

/// Eq. (2) integrated exactly for a body rate omega held constant over dt: R(t+dt) = R Exp(omega
/// dt).
inline Eigen::Matrix3d step(const Eigen::Matrix3d& r, const Eigen::Vector3d& omega, double dt) {
  return to_eigen(mul(mat3(r), exp(dt * vec3(omega))));
}

/// atan2(y, x) for y >= 0, in [0, pi], within 3 ulp of std::atan2 for finite arguments (2.0 at
/// worst over 2e7 random and tiny pairs); atan2(0, +-0) is 0 and a NaN argument gives NaN.
///
/// For the cost of eq. (17), evaluated at every step of every rollout, where the library call
/// was a third of the free-flight stage cost: an octant reduction to |t| <= tan(pi/8) and a
/// polynomial, with no library call and no table. atan(t) = t + t^3 p(t^2), p a Chebyshev fit of
/// degree 10 on [0, tan^2(pi/8)] (mpmath, 50 digits; truncation below 6e-18 relative), summed by
/// Estrin's scheme for a short dependency chain.
inline double atan2_upper(double y, double x) {
  if (std::isnan(x) || std::isnan(y)) return x + y;
  constexpr double kTanPi8 = 0.41421356237309503;
  constexpr double q[11] = {-0.3333333333333333,  0.1999999999999552,   -0.14285714284666542,
                            0.11111111015256361,  -0.09090904578123903, 0.07692183190826087,
                            -0.06664511447381948, 0.0585814891280221,   -0.0508544973794026,
                            0.03923165829558719,  -0.01917688711906226};
  const double ax = std::abs(x);
  const double lo = y < ax ? y : ax;
  const double hi = y < ax ? ax : y;
  if (hi == 0.0) return 0.0;
  // atan(lo / hi) in [0, pi/4]; above tan(pi/8) as pi/4 + atan((lo - hi) / (lo + hi)).
  const bool upper = lo > kTanPi8 * hi;
  const double t = upper ? (lo - hi) / (lo + hi) : lo / hi;
  const double z = t * t;
  const double z2 = z * z;
  const double z4 = z2 * z2;
  const double p = ((q[0] + q[1] * z) + z2 * (q[2] + q[3] * z)) +
                   z4 * ((q[4] + q[5] * z) + z2 * (q[6] + q[7] * z)) +
                   (z4 * z4) * ((q[8] + q[9] * z) + z2 * q[10]);
  const double octant = (upper ? std::numbers::pi / 4 : 0.0) + (t + t * z * p);  // atan(lo/hi)
  const double quadrant = y > ax ? std::numbers::pi / 2 - octant : octant;     // atan(y/|x|)
  return x < 0.0 ? std::numbers::pi - quadrant : quadrant;
}

/// atan2_upper lane by lane (the double's function applied to each lane).
template <int W>
AMPPI_LANES_INLINE Lanes<W> atan2_upper(const Lanes<W>& y, const Lanes<W>& x) {
  return lane_math_detail::each(y, x, [](double a, double b) { return atan2_upper(a, b); });
}

/// Geodesic angle between two attitudes, |Log(R_a^T R_b)| in [0, pi]: atan2(sin, cos) of the
/// relative rotation D = R_a^T R_b, sin = |vee(D)| and cos = (tr D - 1) / 2, each summed in the
/// fixed order written here; for attitudes of double or of Lanes<W> (R_a typically a constant
/// goal of double), the square root and atan2 lane by lane.
template <class A, class B>
AMPPI_LANES_INLINE GeometryResult<A, B> angle_between(const Mat3<A>& r_a, const Mat3<B>& r_b) {
  using lane_math::sqrt;
  const Mat3<GeometryResult<A, B>> d = transpose_mul(r_a, r_b);
  const auto sine = sqrt(squared_norm(vee(d)));
  const auto cosine = 0.5 * (((d(0, 0) + d(1, 1)) + d(2, 2)) - 1.0);
  return atan2_upper(sine, cosine);
}

/// angle_between for Eigen matrices.
inline double angle_between(const Eigen::Matrix3d& r_a, const Eigen::Matrix3d& r_b) {
  return angle_between(mat3(r_a), mat3(r_b));
}

/// Geodesic interpolation R_a Exp(s Log(R_a^T R_b)), s in [0, 1]: the matrix form of quaternion
/// slerp (shortest arc).
inline Eigen::Matrix3d interpolate(const Eigen::Matrix3d& r_a, const Eigen::Matrix3d& r_b,
                                   double s) {
  return r_a * exp(s * log(r_a.transpose() * r_b));
}

/// The attitude error of eq. (9), theta_e = 1/2 (R_{B,r}^T R_B - R_B^T R_{B,r})^vee, in F_B.
/// Equals sin(angle) * axis of R_{B,r}^T R_B: the geometric error of Lee et al. [24].
inline Eigen::Vector3d attitude_error(const Eigen::Matrix3d& r_b, const Eigen::Matrix3d& r_b_ref) {
  // (M - M^T)^vee / 2 with M = R_r^T R; vee() already takes the skew part.
  return to_eigen(vee(transpose_mul(mat3(r_b_ref), mat3(r_b))));
}

/// Unit quaternion -> rotation matrix (the quaternion is normalised first).
inline Eigen::Matrix3d from_quaternion(const Eigen::Quaterniond& q) {
  return q.normalized().toRotationMatrix();
}

/// Rotation matrix -> unit quaternion, with w >= 0 so the result is unique.
inline Eigen::Quaterniond to_quaternion(const Eigen::Matrix3d& r) {
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

/// Nearest rotation matrix in the Frobenius norm (U V^T of the SVD, det fixed to +1), for
/// re-orthonormalising an attitude that a long run of products has let drift, or a user's matrix.
inline Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& r) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  if ((u * svd.matrixV().transpose()).determinant() < 0.0) u.col(2) = -u.col(2);
  return u * svd.matrixV().transpose();
}

/// Whether R is a rotation to within tol: R^T R = I and det R = 1.
inline bool is_rotation(const Eigen::Matrix3d& r, double tol = 1e-9) {
  return r.allFinite() &&
         (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= tol &&
         std::abs(r.determinant() - 1.0) <= tol;
}

}  // namespace amppi::so3
