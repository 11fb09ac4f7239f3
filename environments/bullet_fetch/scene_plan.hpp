// What both halves of the scene share: a Bullet link's layout, planned once from the robot model
// (scene_layout.cpp) and built into every episode's world (scene_world.cpp), and Eigen <-> Bullet conversions.
#pragma once

#include <LinearMath/btQuaternion.h>
#include <LinearMath/btTransform.h>
#include <LinearMath/btVector3.h>

#include <Eigen/Geometry>

#include "aacher/robots/model.hpp"

class btCollisionShape;

namespace aacher::bullet_fetch {

// One Bullet link's layout, computed once from the model (all frames at q = 0, in the root frame).
struct LinkPlan {
  int model_joint = -1;
  int parent = -1;  // Bullet index, -1 = base
  robots::Joint::Type type = robots::Joint::Type::Fixed;
  double mass = 0;
  btVector3 inertia;
  btQuaternion rot_parent_to_this;
  btVector3 axis, parent_com_to_pivot, pivot_to_com;
  btCollisionShape *shape = nullptr;  // a compound in the link's COM frame, or null
  double effort = 0, velocity = 0;
};

inline btVector3 bt(const Eigen::Vector3d &v) { return btVector3(btScalar(v.x()), btScalar(v.y()), btScalar(v.z())); }
inline Eigen::Vector3d eig(const btVector3 &v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }
inline btQuaternion bt_quat(const Eigen::Matrix3d &m) {
  const Eigen::Quaterniond q(m);
  return btQuaternion(btScalar(q.x()), btScalar(q.y()), btScalar(q.z()), btScalar(q.w()));
}
inline btTransform bt(const Eigen::Isometry3d &t) {
  return btTransform(bt_quat(t.linear()), bt(Eigen::Vector3d(t.translation())));
}

}  // namespace aacher::bullet_fetch
