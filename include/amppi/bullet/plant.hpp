// BulletPlant: a door or valve world as the runtime's "real" system (runtime::Plant), stepped
// at the plant rate under the wrench of the runtime's own impedance controller.
#pragma once

#include <Eigen/Core>

#include "amppi/bullet/interaction_world.hpp"
#include "amppi/control/types.hpp"

namespace amppi {

/// The plant of the door and valve experiments: its own Bullet world (separate from the
/// planner's model copies), driven by an outside controller through step(w_c, dt), with a
/// disturbance force on the hook tip. Satisfies runtime::Plant<P, InteractionState>.
template <class Object>
class BulletPlant {
 public:
  using World = InteractionWorld<Object>;  ///< DoorWorld or ValveWorld.

  /// Builds the world from `params` and starts it at `start`. Throws std::invalid_argument for
  /// invalid parameters.
  BulletPlant(const typename World::Params& params, const InteractionState& start)
      : world_(params) {
    world_.reset(start);
  }

  /// One plant step of dt under the command wrench w_c ([force; torque] in F_B).
  void step(const Vector6d& w_c, double dt) { world_.step_wrench(w_c, disturbance_, dt); }
  /// External force on the hook tip, in F_W, from now on.
  void set_disturbance(const Eigen::Vector3d& force) { disturbance_ = force; }

  /// The AM's state.
  [[nodiscard]] const RigidBodyState& body() const { return world_.state().body; }
  /// The measured state: everything the world knows (the runtime sets the reference).
  [[nodiscard]] InteractionState estimate() const { return world_.state(); }
  /// The plant's world, e.g. for its object or full state.
  [[nodiscard]] const World& world() const { return world_; }

 private:
  World world_;
  Eigen::Vector3d disturbance_ = Eigen::Vector3d::Zero();
};

}  // namespace amppi
