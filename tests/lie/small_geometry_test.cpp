// Vec3/Mat3 (amppi/lie/small_geometry.hpp): each operation on Lanes<W> equals the same operation
// on double lane by lane, bit for bit, and on double equals Eigen's own (+, -, cross,
// cwiseProduct, squaredNorm) or the products summed left to right as documented; the templated
// so3::exp and angle_between on lanes equal their double forms in every lane, the trigonometric
// branch of Exp and NaN included.
#include "amppi/lie/small_geometry.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

#include "amppi/core/lanes.hpp"
#include "amppi/lie/so3.hpp"

namespace {

using amppi::Lanes;
using amppi::Mat3;
using amppi::Vec3;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr int kW = 4;
using L = Lanes<kW>;

/// The bits of x (so that -0 differs from +0 and NaNs compare).
std::uint64_t bits(double x) {
  std::uint64_t u;
  std::memcpy(&u, &x, sizeof u);
  return u;
}

void expect_same(double a, double b) { EXPECT_EQ(bits(a), bits(b)) << a << " vs " << b; }
void expect_same(const Vector3d& a, const Vector3d& b) {
  for (int i = 0; i < 3; ++i) expect_same(a[i], b[i]);
}
void expect_same(const Matrix3d& a, const Matrix3d& b) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) expect_same(a(i, j), b(i, j));
  }
}

/// kW random vectors and matrices, with the same values in lanes and as Eigen objects.
struct Samples {
  std::array<Vector3d, kW> a, b;
  std::array<Matrix3d, kW> m, n;
  Vec3<L> la, lb;
  Mat3<L> lm, ln;
  explicit Samples(unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    for (int l = 0; l < kW; ++l) {
      for (int i = 0; i < 3; ++i) {
        a[l][i] = u(rng);
        b[l][i] = u(rng);
        for (int j = 0; j < 3; ++j) {
          m[l](i, j) = u(rng);
          n[l](i, j) = u(rng);
        }
      }
      amppi::set_lane(la, l, a[l]);
      amppi::set_lane(lb, l, b[l]);
      amppi::set_lane(lm, l, m[l]);
      amppi::set_lane(ln, l, n[l]);
    }
  }
};

TEST(SmallGeometry, ConversionsRoundTripExactly) {
  const Samples s(1);
  expect_same(amppi::to_eigen(amppi::vec3(s.a[0])), s.a[0]);
  expect_same(amppi::to_eigen(amppi::mat3(s.m[0])), s.m[0]);
  const Mat3<double> m = amppi::mat3(s.m[0]);
  EXPECT_EQ(m(0, 1), s.m[0](0, 1)) << "m(i, j) is entry (i, j)";
  for (int l = 0; l < kW; ++l) {
    expect_same(amppi::get_lane(s.la, l), s.a[l]);
    expect_same(amppi::get_lane(s.lm, l), s.m[l]);
  }
}

TEST(SmallGeometry, AtAndForEachIndexVisitEveryEntryInOrder) {
  amppi::Vec6<double> v{{1.0, 2.0, 3.0}, {4.0, 5.0, 6.0}};
  std::array<int, 6> seen{};
  int count = 0;
  amppi::for_each_index<6>([&](auto i) {
    EXPECT_EQ(amppi::at(v, i), i + 1.0);
    seen[static_cast<std::size_t>(count++)] = i;
    amppi::at(v, i) = -amppi::at(v, i);
  });
  EXPECT_EQ(seen, (std::array<int, 6>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(v.linear.x, -1.0);
  EXPECT_EQ(v.angular.z, -6.0);
  const amppi::Vec6<double> e = amppi::vec6(amppi::to_eigen(v));
  for (int i = 0; i < 6; ++i) EXPECT_EQ(amppi::at(e, i), -(i + 1.0));
}

TEST(SmallGeometry, OnDoubleEqualsEigenToTheBit) {
  for (unsigned seed = 0; seed < 50; ++seed) {
    const Samples s(seed);
    const Vector3d a = s.a[0], b = s.b[0];
    const Matrix3d m = s.m[0], n = s.n[0];
    const Vec3<double> va = amppi::vec3(a), vb = amppi::vec3(b);
    const Mat3<double> mm = amppi::mat3(m), mn = amppi::mat3(n);
    using amppi::to_eigen;
    expect_same(to_eigen(va + vb), Vector3d(a + b));
    expect_same(to_eigen(va - vb), Vector3d(a - b));
    expect_same(to_eigen(0.7 * va), Vector3d(0.7 * a));
    expect_same(to_eigen(amppi::cwise_product(va, vb)), Vector3d(a.cwiseProduct(b)));
    expect_same(amppi::squared_norm(va), a.squaredNorm());
    expect_same(to_eigen(amppi::cross(va, vb)), Vector3d(a.cross(b)));
    expect_same(to_eigen(amppi::row(mm, 2)), Vector3d(m.row(2).transpose()));
    expect_same(to_eigen(amppi::vee(mm)), amppi::so3::vee(m));
    // The products sum each entry left to right, as written out below.
    Matrix3d mn_ref, mtn_ref;
    Vector3d ma_ref, mta_ref;
    for (int i = 0; i < 3; ++i) {
      ma_ref[i] = m(i, 0) * a[0] + m(i, 1) * a[1] + m(i, 2) * a[2];
      mta_ref[i] = m(0, i) * a[0] + m(1, i) * a[1] + m(2, i) * a[2];
      for (int j = 0; j < 3; ++j) {
        mn_ref(i, j) = m(i, 0) * n(0, j) + m(i, 1) * n(1, j) + m(i, 2) * n(2, j);
        mtn_ref(i, j) = m(0, i) * n(0, j) + m(1, i) * n(1, j) + m(2, i) * n(2, j);
      }
    }
    expect_same(to_eigen(amppi::mul(mm, mn)), mn_ref);
    expect_same(to_eigen(amppi::transpose_mul(mm, mn)), mtn_ref);
    expect_same(to_eigen(amppi::mul(mm, va)), ma_ref);
    expect_same(to_eigen(amppi::transpose_mul(mm, va)), mta_ref);
    // And they are the products (to rounding).
    EXPECT_LE((to_eigen(amppi::mul(mm, mn)) - m * n).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_LE((to_eigen(amppi::transpose_mul(mm, va)) - m.transpose() * a).cwiseAbs().maxCoeff(),
              1e-14);
  }
}

TEST(SmallGeometry, OnLanesEqualsOnDoubleInEveryLane) {
  for (unsigned seed = 0; seed < 50; ++seed) {
    const Samples s(seed);
    const Vec3<L> sum = s.la + s.lb, difference = s.la - s.lb, scaled = 0.7 * s.la;
    const Vec3<L> lane_scaled = s.la.x * s.lb, product = amppi::cwise_product(s.la, s.lb);
    const Vec3<L> cross = amppi::cross(s.la, s.lb), row = amppi::row(s.lm, 1);
    const Vec3<L> vee = amppi::vee(s.lm), ma = amppi::mul(s.lm, s.la);
    const Vec3<L> mta = amppi::transpose_mul(s.lm, s.la);
    const Mat3<L> mn = amppi::mul(s.lm, s.ln), mtn = amppi::transpose_mul(s.lm, s.ln);
    const L norm = amppi::squared_norm(s.la);
    // Mixed operands: a double goal against lanes.
    const Mat3<double> goal = amppi::mat3(s.n[0]);
    const Vec3<double> offset = amppi::vec3(s.b[0]);
    const Mat3<L> goal_t_m = amppi::transpose_mul(goal, s.lm);
    const Vec3<L> minus_offset = s.la - offset;
    for (int l = 0; l < kW; ++l) {
      using amppi::to_eigen;
      const Vec3<double> a = amppi::vec3(s.a[l]), b = amppi::vec3(s.b[l]);
      const Mat3<double> m = amppi::mat3(s.m[l]), n = amppi::mat3(s.n[l]);
      expect_same(amppi::get_lane(sum, l), to_eigen(a + b));
      expect_same(amppi::get_lane(difference, l), to_eigen(a - b));
      expect_same(amppi::get_lane(scaled, l), to_eigen(0.7 * a));
      expect_same(amppi::get_lane(lane_scaled, l), to_eigen(a.x * b));
      expect_same(amppi::get_lane(product, l), to_eigen(amppi::cwise_product(a, b)));
      expect_same(amppi::get_lane(cross, l), to_eigen(amppi::cross(a, b)));
      expect_same(amppi::get_lane(row, l), to_eigen(amppi::row(m, 1)));
      expect_same(amppi::get_lane(vee, l), to_eigen(amppi::vee(m)));
      expect_same(amppi::get_lane(ma, l), to_eigen(amppi::mul(m, a)));
      expect_same(amppi::get_lane(mta, l), to_eigen(amppi::transpose_mul(m, a)));
      expect_same(amppi::get_lane(mn, l), to_eigen(amppi::mul(m, n)));
      expect_same(amppi::get_lane(mtn, l), to_eigen(amppi::transpose_mul(m, n)));
      expect_same(norm.get(l), amppi::squared_norm(a));
      expect_same(amppi::get_lane(goal_t_m, l), to_eigen(amppi::transpose_mul(goal, m)));
      expect_same(amppi::get_lane(minus_offset, l), to_eigen(a - offset));
    }
  }
}

TEST(SmallGeometry, So3ExpOnLanesEqualsTheDoubleInEveryLaneOnBothBranches) {
  // Per batch, lanes on either side of the series' range, the boundary, zero and NaN.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::array<std::array<Vector3d, kW>, 3> batches{{
      {Vector3d(0.003, -0.002, 0.004), Vector3d(0.5, 1.0, -2.0), Vector3d::Zero(),
       Vector3d(0.1, 0.0, 0.0)},
      {Vector3d(0.0, 0.0, 3.14159), Vector3d(-1e-9, 2e-9, 0.0), Vector3d(0.0999, 0.0, 0.0),
       Vector3d(nan, 0.0, 0.0)},
      {Vector3d(0.02, 0.03, -0.05), Vector3d(0.01, 0.0, 0.0), Vector3d(0.0, 0.05, 0.0),
       Vector3d(-0.04, 0.04, 0.04)},  // all in the series' range
  }};
  for (const auto& phis : batches) {
    Vec3<L> phi;
    for (int l = 0; l < kW; ++l) amppi::set_lane(phi, l, phis[l]);
    const Mat3<L> r = amppi::so3::exp(phi);
    for (int l = 0; l < kW; ++l) {
      expect_same(amppi::get_lane(r, l), amppi::so3::exp(phis[l]));
      expect_same(amppi::get_lane(r, l), amppi::to_eigen(amppi::so3::exp(amppi::vec3(phis[l]))));
    }
  }
  // And the double is Exp: against Eigen's angle-axis away from the identity.
  const Vector3d phi(0.4, -1.2, 2.0);
  const Matrix3d reference = Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
  EXPECT_LE((amppi::so3::exp(phi) - reference).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(SmallGeometry, AngleBetweenOnLanesEqualsTheDoubleInEveryLane) {
  for (unsigned seed = 0; seed < 20; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-2.0, 2.0);
    const Matrix3d goal = amppi::so3::exp(Vector3d(u(rng), u(rng), u(rng)));
    std::array<Matrix3d, kW> r;
    Mat3<L> lr;
    for (int l = 0; l < kW; ++l) {
      r[l] = amppi::so3::exp(Vector3d(u(rng), u(rng), u(rng)));
      amppi::set_lane(lr, l, r[l]);
    }
    const L angle = amppi::so3::angle_between(amppi::mat3(goal), lr);
    for (int l = 0; l < kW; ++l) expect_same(angle.get(l), amppi::so3::angle_between(goal, r[l]));
  }
}

}  // namespace
