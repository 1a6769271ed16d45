// The free-flight closed-loop model (eqs. 14-15): Model conformance, agreement with the control
// layer it composes, parameter checks, and the free-flight cost.
#include "amppi/models/free_flight.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "amppi/control/impedance.hpp"
#include "amppi/core/concepts.hpp"
#include "amppi/lie/so3.hpp"
#include "amppi/models/free_flight_cost.hpp"
#include "free_flight_states.hpp"

namespace {

using amppi::FreeFlightCost;
using amppi::FreeFlightModel;
using amppi::FreeFlightParams;
using amppi::FreeFlightState;
using amppi::Vector6d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

static_assert(amppi::Model<FreeFlightModel>);
static_assert(amppi::CostFor<FreeFlightCost, FreeFlightModel>);

constexpr double kDt = 0.015;  // the paper's MPPI step

FreeFlightState hover_at(const Vector3d& p) {
  FreeFlightState x;
  x.body.position = p;
  x.reference.position = p;
  return x;
}

using amppi::testing::moving_state;

Vector6d input(int i) {
  Vector6d a;
  a << std::sin(0.2 * i), -0.5, 0.3 * std::cos(0.1 * i), 0.2, -0.4 * std::sin(0.3 * i), 1.0;
  return a;
}

bool bit_equal(const FreeFlightState& a, const FreeFlightState& b) {
  return a.body.position == b.body.position && a.body.attitude == b.body.attitude &&
         a.body.linear_velocity == b.body.linear_velocity &&
         a.body.angular_velocity == b.body.angular_velocity &&
         a.reference.position == b.reference.position &&
         a.reference.attitude == b.reference.attitude &&
         a.reference.linear_velocity == b.reference.linear_velocity &&
         a.reference.angular_velocity == b.reference.angular_velocity &&
         a.reference.acceleration == b.reference.acceleration;
}

TEST(FreeFlightModel, ResetIsExactAndRolloutsRepeatBitForBit) {
  FreeFlightModel model;
  model.reset(moving_state());
  EXPECT_TRUE(bit_equal(model.state(), moving_state()));
  for (int i = 0; i < 66; ++i) model.step(input(i), kDt);
  const FreeFlightState first = model.state();
  model.reset(moving_state());
  for (int i = 0; i < 66; ++i) model.step(input(i), kDt);
  EXPECT_TRUE(bit_equal(model.state(), first));
  EXPECT_TRUE(first.all_finite());
}

TEST(FreeFlightModel, CopiesAreIndependent) {
  FreeFlightModel a;
  a.reset(moving_state());
  FreeFlightModel b = a;
  for (int i = 0; i < 10; ++i) b.step(input(i), kDt);
  EXPECT_TRUE(bit_equal(a.state(), moving_state()));
  a.set_external_wrench(Vector6d::Constant(1.0));
  FreeFlightModel c = a;
  c.set_external_wrench(Vector6d::Zero());
  a.step(input(0), kDt);
  c.step(input(0), kDt);
  EXPECT_FALSE(bit_equal(a.state(), c.state()));
}

TEST(FreeFlightModel, HoverWithZeroInputStaysPut) {
  FreeFlightModel model;
  const FreeFlightState x0 = hover_at(Vector3d(1.0, 2.0, 3.0));
  model.reset(x0);
  for (int i = 0; i < 1000; ++i) model.step(Vector6d::Zero(), kDt);
  EXPECT_LT((model.state().body.position - x0.body.position).norm(), 1e-12);
  EXPECT_LT((model.state().body.attitude - Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT(
      (model.last_wrench() - FreeFlightModel().body().gravity_wrench(Matrix3d::Identity())).norm(),
      1e-12);
}

TEST(FreeFlightModel, OneStepIsSubstepsOfControllerBodyAndReference) {
  // Eq. (15) as the digital loop runs it: in each of the substeps, eq. (10) from the current x
  // and x_r, the rigid body (eqs. 1-4) under that wrench, then eqs. (12)-(13).
  FreeFlightParams p;
  p.controller_substeps = 3;
  FreeFlightModel model(p);
  model.reset(moving_state());
  const amppi::ImpedanceController controller(p.body, p.impedance);
  const amppi::RigidBody body(p.body);
  FreeFlightState x = moving_state();
  for (int i = 0; i < 20; ++i) {
    model.step(input(i), kDt);
    x.reference.acceleration = input(i);
    for (int k = 0; k < 3; ++k) {
      const Vector6d w = controller.wrench(x.body, x.reference);
      body.integrate(x.body, w, Vector6d::Zero(), kDt / 3);
      amppi::ReferenceIntegrator::step(x.reference, input(i), kDt / 3);
    }
  }
  EXPECT_TRUE(bit_equal(model.state(), x));
}

TEST(FreeFlightModel, MoreSubstepsConvergeToTheContinuousLoop) {
  // The controller period matters (a zero-order hold), but 250 Hz is close to continuous for
  // these gains: over a 1 s horizon, 4 substeps are within 1 cm of 64.
  const auto run = [](int substeps) {
    FreeFlightParams p;
    p.controller_substeps = substeps;
    FreeFlightModel model(p);
    model.reset(moving_state());
    for (int i = 0; i < 66; ++i) model.step(input(i), kDt);
    return model.state().body;
  };
  const auto fine = run(64);
  const auto paper = run(4);
  EXPECT_LT((paper.position - fine.position).norm(), 1e-2);
  EXPECT_LT(amppi::so3::angle_between(paper.attitude, fine.attitude), 1e-2);
}

TEST(FreeFlightModel, InvalidParametersThrowNamingTheField) {
  FreeFlightParams p;
  p.controller_substeps = 0;
  try {
    FreeFlightModel m(p);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("controller_substeps = 0"), std::string::npos) << e.what();
  }
  p = {};
  p.body.inertia_diagonal.x() = 0.0;
  EXPECT_THROW(FreeFlightModel{p}, std::invalid_argument);
  p = {};
  p.impedance.damping(1, 1) = -5.0;
  try {
    FreeFlightModel m(p);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("damping"), std::string::npos) << e.what();
  }
}

TEST(FreeFlightCost, IsEq17PlusTwistTermsAndReportsEachTerm) {
  const Vector3d goal(2.0, 0.0, 1.0);
  const Matrix3d goal_r = amppi::so3::exp(Vector3d(0.0, 0.0, M_PI / 2));
  const FreeFlightCost cost(goal, goal_r);
  EXPECT_EQ(FreeFlightCost::names[0], "pose");
  FreeFlightState x = moving_state();
  const auto terms = cost.stage_terms(x, Vector6d::Zero(), 0.0);
  const double angle = amppi::so3::angle_between(goal_r, x.body.attitude);
  EXPECT_NEAR(terms[0], 20.0 * (x.body.position - goal).squaredNorm() + 10.0 * angle * angle,
              1e-12);
  EXPECT_NEAR(terms[0] + terms[1] + terms[2], cost.stage(x, Vector6d::Zero(), 0.0), 1e-12);
  EXPECT_NEAR(cost.terminal(x), 10.0 * (terms[0] + terms[1]), 1e-9);
  // At the goal, at rest: zero.
  x.body.position = goal;
  x.body.attitude = goal_r;
  x.body.linear_velocity.setZero();
  x.body.angular_velocity.setZero();
  EXPECT_EQ(cost.stage(x, Vector6d::Zero(), 0.0), 0.0);
}

}  // namespace
