// The pose cost of eq. (17).
#include "amppi/costs/pose.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "amppi/costs/term_cost.hpp"
#include "amppi/lie/so3.hpp"

namespace {

using amppi::PoseCost;
using Eigen::Matrix3d;
using Eigen::Vector3d;

TEST(PoseCost, IsEq17WithTheSo3LogAsTheAttitudeDifference) {
  PoseCost c;
  c.goal_position = Vector3d(1.0, 2.0, 3.0);
  c.goal_attitude = amppi::so3::exp(Vector3d(0.1, 0.2, 0.3));
  c.position_weight = 20.0;
  c.attitude_weight = 10.0;
  const Vector3d r(1.5, 2.0, 2.0);
  const Vector3d dphi(0.3, -0.2, 0.1);
  const Matrix3d rb = c.goal_attitude * amppi::so3::exp(dphi);
  // (q - q*)^T Q_q (q - q*), q - q* = [r - r*; Log(R*^T R)].
  Eigen::Matrix<double, 6, 1> e;
  e << r - c.goal_position, amppi::so3::log(c.goal_attitude.transpose() * rb);
  Eigen::Matrix<double, 6, 1> q;
  q << 20, 20, 20, 10, 10, 10;
  EXPECT_NEAR(c(r, rb), e.dot(q.asDiagonal() * e), 1e-12);
  EXPECT_NEAR(c.position_term(r), 20.0 * 1.25, 1e-12);
  EXPECT_NEAR(c.attitude_term(rb), 10.0 * dphi.squaredNorm(), 1e-12);
}

TEST(PoseCost, AttitudeTermIsTheSquaredGeodesicAngleUpToPi) {
  PoseCost c;
  for (double angle : {0.0, 0.5, 3.0, M_PI}) {
    const Matrix3d rb = amppi::so3::exp(angle * Vector3d(0.0, 0.6, 0.8));
    EXPECT_NEAR(c.attitude_term(rb), 10.0 * angle * angle, 1e-9) << angle;
  }
}

TEST(PoseCost, EvaluatesAnyStateWithABodyMember) {
  struct S {
    amppi::RigidBodyState body;
    double object = 0.0;
  };
  S s;
  s.body.position = Vector3d(0.0, 0.0, 1.0);
  PoseCost c;
  EXPECT_DOUBLE_EQ(c(s), 20.0);
  EXPECT_DOUBLE_EQ(c(s.body), 20.0);
  const amppi::TermCost<S, PoseCost> cost;
  EXPECT_DOUBLE_EQ(cost.stage(s, Eigen::Matrix<double, 1, 1>::Zero(), 0.0), 20.0);
}

}  // namespace
