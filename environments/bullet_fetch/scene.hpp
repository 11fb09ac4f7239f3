// The Bullet side of the Fetch tasks: the arm as a btMultiBody built from the neutral robot model, a table, a
// floor, one free object, and the joint motors that follow the IK's targets (arm.hpp).
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "aacher/robots/model.hpp"
#include "arm.hpp"

class btCollisionShape;
class btDefaultCollisionConfiguration;

namespace aacher::bullet_fetch {

struct LinkPlan;  // one Bullet link's layout (scene_plan.hpp)

// What a scene contains, fixed per task.
struct SceneSpec {
  bool has_object = true;
  bool cylinder = false;                             // a puck instead of a box
  Eigen::Vector3d object_half{0.025, 0.025, 0.025};  // box half extents; puck: radius, radius, half-height
  double object_mass = 2.0;
  double object_friction = 1.0;
  double table_friction = 0.5;  // Bullet multiplies the two bodies' coefficients
  bool floor = true;            // a floor at z = 0 (friction 1.0) catches what leaves the table, as Gymnasium's does
  Eigen::Vector3d table_centre{1.3, 0.75, 0.2};
  Eigen::Vector3d table_half{0.25, 0.35, 0.2};
  Eigen::Isometry3d robot_base = Eigen::Isometry3d::Identity();
  double substep = 0.002;     // seconds per Bullet step
  bool lock_fingers = false;  // weld the fingers shut (tasks with the gripper held closed): fewer links
};

// The state to start an episode from.
struct SceneStart {
  ArmVector arm_q;      // arm joint positions
  double finger_q = 0;  // each finger's opening, metres
  Eigen::Vector3d object_pos = Eigen::Vector3d::Zero();
};

// One simulated world. Rebuilt from scratch for every episode so no Bullet cache (contact manifolds, warm
// starting, broadphase pairs) carries over: reset(seed) then reproduces an episode bit for bit.
class Scene {
 public:
  // Builds the immutable parts (collision shapes, multibody layout) from the model.
  Scene(const robots::RobotModel &model, const ArmChain &chain, const SceneSpec &spec);
  ~Scene();
  Scene(const Scene &) = delete;
  Scene &operator=(const Scene &) = delete;

  void start(const SceneStart &s);  // a fresh Bullet world in state s
  // Motor targets: arm joint positions and velocities, and each finger's opening (clipped to the joint's range;
  // ignored when the fingers are welded shut).
  void set_targets(const ArmVector &arm_q, const ArmVector &arm_qd, const Eigen::Vector2d &finger_q);
  void substep();

  ArmVector arm_q() const;
  ArmVector arm_qd() const;
  Eigen::Vector2d finger_q() const;
  Eigen::Vector2d finger_qd() const;
  Eigen::Vector3d object_pos() const;
  Eigen::Matrix3d object_rot() const;
  Eigen::Vector3d object_velp() const;
  Eigen::Vector3d object_velr() const;

 private:
  struct World;
  void make_static_shapes();                            // table, floor, object: the shapes outside the robot
  void add_robot(World &w, const SceneStart &s) const;  // the multibody at the start posture, with its colliders
  void add_motors(World &w) const;
  void add_bodies(World &w, const Eigen::Vector3d &object_pos) const;  // floor, table, object

  SceneSpec spec_;
  std::vector<LinkPlan> plan_;                             // one per Bullet link, in Bullet order
  std::vector<int> arm_links_;                             // Bullet link of each arm coordinate
  std::vector<int> finger_links_;                          // Bullet links of the two fingers, empty when locked
  std::vector<double> finger_upper_;                       // their opening limits
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;  // owns every shape, shared by the worlds
  btCollisionShape *base_shape_ = nullptr;
  btCollisionShape *table_shape_ = nullptr;
  btCollisionShape *floor_shape_ = nullptr;
  btCollisionShape *object_shape_ = nullptr;
  std::unique_ptr<btDefaultCollisionConfiguration> config_;  // outlives every world (their manifolds live in it)
  struct WorldDeleter {  // World is complete in scene_world.cpp only
    void operator()(World *w) const;
  };
  std::unique_ptr<World, WorldDeleter> world_;
};

}  // namespace aacher::bullet_fetch
