// ReferenceTrajectory: sampling reproduces an integrated reference, is continuous across knots,
// holds the last pose after the end, and rejects bad knots.
#include "amppi/control/trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "amppi/control/reference.hpp"
#include "amppi/lie/so3.hpp"

namespace {

using amppi::ReferenceIntegrator;
using amppi::ReferenceState;
using amppi::ReferenceTrajectory;
using amppi::Vector6d;
using Eigen::Vector3d;

constexpr double kDt = 0.015;

Vector6d acceleration_at(int i) {
  Vector6d a;
  a << std::sin(0.3 * i), std::cos(0.2 * i), 0.5, 0.4 * std::sin(0.1 * i), -0.3,
      0.8 * std::cos(0.25 * i);
  return a;
}

ReferenceState start() {
  ReferenceState x;
  x.position = Vector3d(1.0, 0.0, 1.5);
  x.linear_velocity = Vector3d(0.2, -0.1, 0.0);
  x.angular_velocity = Vector3d(0.0, 0.1, 0.6);
  return x;
}

// Knots every kDt from a piecewise-constant a_r, as the planner's rollout produces them.
ReferenceTrajectory planned(double t0, int n) {
  ReferenceTrajectory traj;
  ReferenceState x = start();
  traj.push_back(t0, x);
  for (int i = 0; i < n; ++i) {
    ReferenceIntegrator::step(x, acceleration_at(i), kDt);
    traj.push_back(t0 + (i + 1) * kDt, x);
  }
  return traj;
}

TEST(ReferenceTrajectory, SamplesReproduceTheIntegratedReference) {
  const double t0 = 10.0;
  const ReferenceTrajectory traj = planned(t0, 66);
  EXPECT_EQ(traj.size(), 67u);
  EXPECT_DOUBLE_EQ(traj.start_time(), t0);
  EXPECT_NEAR(traj.end_time(), t0 + 66 * kDt, 1e-12);
  ReferenceState x = start();
  for (int i = 0; i < 66; ++i) {
    // Within segment i, exactly integrating from knot i is the truth.
    for (double s : {0.0, 0.3, 0.77}) {
      ReferenceState truth = x;
      if (s > 0.0) ReferenceIntegrator::step(truth, acceleration_at(i), s * kDt);
      const ReferenceState got = traj.sample(t0 + (i + s) * kDt);
      EXPECT_LT((got.position - truth.position).norm(), 1e-12) << i << " " << s;
      EXPECT_LT((got.linear_velocity - truth.linear_velocity).norm(), 1e-12);
      EXPECT_LT((got.angular_velocity - truth.angular_velocity).norm(), 1e-12);
      // Slerp assumes a constant rate over the segment: error ~ |alpha| dt^2 / 8.
      EXPECT_LT(amppi::so3::angle_between(got.attitude, truth.attitude), 1e-4);
      EXPECT_TRUE(amppi::so3::is_rotation(got.attitude, 1e-13));
      if (s > 0.0) {
        EXPECT_EQ(got.acceleration, acceleration_at(i));
      }
    }
    ReferenceIntegrator::step(x, acceleration_at(i), kDt);
  }
}

TEST(ReferenceTrajectory, SamplingIsContinuousAcrossKnots) {
  const ReferenceTrajectory traj = planned(0.0, 20);
  const double eps = 1e-9;
  for (std::size_t i = 1; i + 1 < traj.size(); ++i) {
    const double t = traj.time(i);
    const ReferenceState before = traj.sample(t - eps);
    const ReferenceState after = traj.sample(t + eps);
    EXPECT_LT((before.position - after.position).norm(), 1e-8);
    EXPECT_LT((before.linear_velocity - after.linear_velocity).norm(), 1e-8);
    EXPECT_LT((before.angular_velocity - after.angular_velocity).norm(), 1e-8);
    EXPECT_LT(amppi::so3::angle_between(before.attitude, after.attitude), 1e-8);
    // And a knot is returned as it was pushed.
    const ReferenceState at = traj.sample(t);
    EXPECT_LT((at.position - traj.knot(i).position).norm(), 1e-14);
    EXPECT_LT((at.attitude - traj.knot(i).attitude).norm(), 1e-14);
  }
}

TEST(ReferenceTrajectory, HoldsTheLastPoseAfterTheEndAndTheFirstBeforeTheStart) {
  const ReferenceTrajectory traj = planned(2.0, 10);
  const ReferenceState& last = traj.knot(traj.size() - 1);
  for (double dt : {1e-6, 0.5, 100.0}) {
    const ReferenceState held = traj.sample(traj.end_time() + dt);
    EXPECT_EQ(held.position, last.position);
    EXPECT_EQ(held.attitude, last.attitude);
    EXPECT_EQ(held.linear_velocity, Vector3d::Zero());
    EXPECT_EQ(held.angular_velocity, Vector3d::Zero());
    EXPECT_EQ(held.acceleration, Vector6d::Zero());
  }
  const ReferenceState at_end = traj.sample(traj.end_time());
  EXPECT_EQ(at_end.linear_velocity, last.linear_velocity);
  const ReferenceState early = traj.sample(0.0);
  EXPECT_EQ(early.position, traj.knot(0).position);
  EXPECT_EQ(early.linear_velocity, traj.knot(0).linear_velocity);
}

TEST(ReferenceTrajectory, RejectsBadKnotsAndEmptySampling) {
  ReferenceTrajectory traj;
  EXPECT_TRUE(traj.empty());
  EXPECT_THROW(traj.sample(0.0), std::out_of_range);
  traj.push_back(1.0, ReferenceState{});
  EXPECT_THROW(traj.push_back(1.0, ReferenceState{}), std::invalid_argument);
  EXPECT_THROW(traj.push_back(0.5, ReferenceState{}), std::invalid_argument);
  EXPECT_THROW(traj.push_back(std::nan(""), ReferenceState{}), std::invalid_argument);
  try {
    traj.push_back(0.5, ReferenceState{});
    FAIL() << "a knot before the last was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("time = 0.5"), std::string::npos) << e.what();
  }
  // A single knot is held at any time.
  EXPECT_EQ(traj.sample(5.0).position, Vector3d::Zero());
  traj.clear();
  EXPECT_TRUE(traj.empty());
  EXPECT_EQ(traj.size(), 0u);
}

}  // namespace
