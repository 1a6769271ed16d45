// Invalid geometry, placement or settings throw std::invalid_argument naming the field and the
// value, both from validate() and from the worlds' constructors.
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"

namespace amppi {
namespace {

/// Expects `build` to throw std::invalid_argument whose message contains every one of `parts`.
void expect_rejected(const std::function<void()>& build, std::initializer_list<std::string> parts) {
  try {
    build();
    ADD_FAILURE() << "no exception; expected one mentioning " << *parts.begin();
  } catch (const std::invalid_argument& e) {
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << e.what() << "' does not mention '" << part << "'";
    }
  }
}

template <class Params, class World>
void expect_world_rejects(void (*edit)(Params&), std::initializer_list<std::string> parts) {
  Params p;
  edit(p);
  expect_rejected([&] { p.validate(); }, parts);
  expect_rejected([&] { World world(p); }, parts);
}

TEST(BulletParams, DefaultsAreValid) {
  EXPECT_NO_THROW(DoorWorldParams{}.validate());
  EXPECT_NO_THROW(ValveWorldParams{}.validate());
}

TEST(BulletParams, DoorFieldsAreChecked) {
  using P = DoorWorldParams;
  using W = DoorWorld;
  expect_world_rejects<P, W>([](P& p) { p.object.width = -0.36; }, {"DoorParams", "width", "-0.36"});
  expect_world_rejects<P, W>([](P& p) { p.object.mass = 0.0; }, {"DoorParams", "mass", "0"});
  expect_world_rejects<P, W>([](P& p) { p.object.hinge_friction = -1.0; },
                             {"hinge_friction", "-1"});
  expect_world_rejects<P, W>([](P& p) { p.object.hinge_damping = std::nan(""); },
                             {"hinge_damping", "nan"});
  expect_world_rejects<P, W>([](P& p) { p.object.handle_standoff = 0.005; },
                             {"handle_standoff", "0.005", "handle_radius"});
  expect_world_rejects<P, W>([](P& p) { p.object.handle_height = 0.7; }, {"handle_height", "0.7"});
  expect_world_rejects<P, W>([](P& p) { p.object.handle_edge_offset = 0.5; },
                             {"handle_edge_offset", "0.5"});
  expect_world_rejects<P, W>([](P& p) { p.object.handle_leg_inset = 0.08; },
                             {"handle_leg_inset", "0.08", "handle_length / 2"});
  expect_world_rejects<P, W>([](P& p) { p.object.handle_leg_inset = -0.01; },
                             {"handle_leg_inset", "-0.01"});
  expect_world_rejects<P, W>([](P& p) { p.object.gap_reach = -0.01; }, {"gap_reach", "-0.01"});
  expect_world_rejects<P, W>([](P& p) { p.object.max_angle = 4.0; }, {"max_angle", "4"});
  expect_world_rejects<P, W>(
      [](P& p) { p.object.hinge_position.y() = std::numeric_limits<double>::infinity(); },
      {"hinge_position", "inf"});
  expect_world_rejects<P, W>([](P& p) { p.object.heading = std::nan(""); }, {"heading", "nan"});
}

TEST(BulletParams, ValveFieldsAreChecked) {
  using P = ValveWorldParams;
  using W = ValveWorld;
  expect_world_rejects<P, W>([](P& p) { p.object.rim_radius = 0.0; }, {"ValveParams", "rim_radius"});
  expect_world_rejects<P, W>([](P& p) { p.object.rim_segments = 3; }, {"rim_segments", "3"});
  expect_world_rejects<P, W>([](P& p) { p.object.hub_radius = 0.2; }, {"hub_radius", "0.2"});
  expect_world_rejects<P, W>([](P& p) { p.object.friction = -0.1; }, {"friction", "-0.1"});
  expect_world_rejects<P, W>([](P& p) { p.object.spoke_radius = -0.01; }, {"spoke_radius"});
}

TEST(BulletParams, ManipulatorAndSettingsAreChecked) {
  using P = DoorWorldParams;
  using W = DoorWorld;
  expect_world_rejects<P, W>([](P& p) { p.geometry.rod_length = 0.1; },
                             {"AerialManipulatorGeometry", "rod_length", "0.1"});
  expect_world_rejects<P, W>([](P& p) { p.geometry.rod_radius = 0.0; }, {"rod_radius", "0"});
  expect_world_rejects<P, W>([](P& p) { p.physics.controller_substeps = 0; },
                             {"BulletSettings", "controller_substeps", "0"});
  expect_world_rejects<P, W>([](P& p) { p.physics.physics_substeps = -2; },
                             {"physics_substeps", "-2"});
  expect_world_rejects<P, W>([](P& p) { p.physics.solver_iterations = 0; },
                             {"solver_iterations", "0"});
  expect_world_rejects<P, W>([](P& p) { p.physics.contact_friction = -0.3; },
                             {"contact_friction", "-0.3"});
  // The control layer's own checks come through too.
  expect_world_rejects<P, W>([](P& p) { p.body.mass = -4.4; }, {"RigidBodyParams", "mass", "-4.4"});
}

}  // namespace
}  // namespace amppi
