// The Bullet side of the Fetch tasks: the arm as a btMultiBody built from the neutral robot model, a table,
// one free object, and the gripper controller (damped-least-squares IK feeding joint position motors).
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "aacher/robots/model.hpp"

class btCollisionShape;
class btDefaultCollisionConfiguration;

namespace aacher::bullet_fetch {

// The arm has 7 joints (checked when the chain is made); fixed sizes keep the IK allocation-free.
constexpr int kArmDof = 7;
using ArmVector = Eigen::Matrix<double, kArmDof, 1>;
using ArmJacobian = Eigen::Matrix<double, 6, kArmDof>;

// Forward kinematics and the Jacobian of the chain from the robot's root to the grip site.
struct ArmChain {
  struct Step {
    Eigen::Isometry3d origin;  // joint frame in the parent link frame
    Eigen::Vector3d axis;      // in the joint frame
    int q_index;               // index into the arm's joint vector, -1 for a fixed joint
    bool prismatic;
  };
  std::vector<Step> steps;                                 // root -> site
  Eigen::Isometry3d site = Eigen::Isometry3d::Identity();  // the site in the last link's frame
  std::vector<int> joints;                                 // model joint index of each arm coordinate, root first
  ArmVector lower, upper;                                  // joint limits (+-inf for continuous joints)

  // Site pose for arm coordinates q, with the robot's root at `base`; J (6 x n, linear rows first) if not null.
  Eigen::Isometry3d forward(const ArmVector &q, const Eigen::Isometry3d &base, ArmJacobian *J) const;
};

ArmChain make_chain(const robots::RobotModel &model, const std::string &site_link);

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
  struct LinkPlan;
  struct World;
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
  std::unique_ptr<World> world_;
};

}  // namespace aacher::bullet_fetch
