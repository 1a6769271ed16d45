// 3x3 products written out element by element for the hot paths. Eigen's generic small-product
// kernels mix packet and scalar stores, so a product that feeds the next one in a dependency
// chain (one controller period into the next) stalls on store-to-load forwarding: measured
// 12-26 ns latency for R * E or R * v against 3 ns for these forms (x86-64, GCC 12, -O3).
#pragma once

#include <Eigen/Core>

namespace amppi::detail {

/// a b
inline Eigen::Matrix3d mul(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  Eigen::Matrix3d c;
  for (int j = 0; j < 3; ++j) {
    c.col(j) = a.col(0) * b(0, j) + a.col(1) * b(1, j) + a.col(2) * b(2, j);
  }
  return c;
}

/// a^T b
inline Eigen::Matrix3d transpose_mul(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  Eigen::Matrix3d c;
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      c(i, j) = a(0, i) * b(0, j) + a(1, i) * b(1, j) + a(2, i) * b(2, j);
    }
  }
  return c;
}

/// a v
inline Eigen::Vector3d mul(const Eigen::Matrix3d& a, const Eigen::Vector3d& v) {
  return {a(0, 0) * v[0] + a(0, 1) * v[1] + a(0, 2) * v[2],
          a(1, 0) * v[0] + a(1, 1) * v[1] + a(1, 2) * v[2],
          a(2, 0) * v[0] + a(2, 1) * v[1] + a(2, 2) * v[2]};
}

/// a^T v
inline Eigen::Vector3d transpose_mul(const Eigen::Matrix3d& a, const Eigen::Vector3d& v) {
  return {a(0, 0) * v[0] + a(1, 0) * v[1] + a(2, 0) * v[2],
          a(0, 1) * v[0] + a(1, 1) * v[1] + a(2, 1) * v[2],
          a(0, 2) * v[0] + a(1, 2) * v[1] + a(2, 2) * v[2]};
}

/// a x b
inline Eigen::Vector3d cross(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

}  // namespace amppi::detail
