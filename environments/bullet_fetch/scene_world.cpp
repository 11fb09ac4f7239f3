// The per-episode half of a Scene: a fresh Bullet world built from the plan (the robot, its motors, the
// floor, the table and the object), its motor targets, one substep, and the state the env observes.
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>

#include "scene.hpp"
#include "scene_plan.hpp"

namespace aacher::bullet_fetch {
namespace {

using robots::Joint;

constexpr int kStaticGroup = btBroadphaseProxy::StaticFilter;
constexpr int kDynamicGroup = btBroadphaseProxy::DefaultFilter;
constexpr int kObjectBit = btBroadphaseProxy::DebrisFilter;  // the object alone carries it: the floor's mask
constexpr int kObjectGroup = kDynamicGroup | kObjectBit;
constexpr double kRobotFriction = 1.0;

// The robot's btMultiBody from the plan: a fixed base, one link per planned link.
std::unique_ptr<btMultiBody> make_multibody(const std::vector<LinkPlan> &plan) {
  const int n = static_cast<int>(plan.size());
  auto mb = std::make_unique<btMultiBody>(n, btScalar(0), btVector3(0, 0, 0), true, false);
  for (int i = 0; i < n; ++i) {
    const LinkPlan &p = plan[i];
    const auto m = btScalar(p.mass);
    switch (p.type) {
      case Joint::Type::Revolute:
      case Joint::Type::Continuous:
        mb->setupRevolute(i, m, p.inertia, p.parent, p.rot_parent_to_this, p.axis, p.parent_com_to_pivot,
                          p.pivot_to_com, true);
        break;
      case Joint::Type::Prismatic:
        mb->setupPrismatic(i, m, p.inertia, p.parent, p.rot_parent_to_this, p.axis, p.parent_com_to_pivot,
                           p.pivot_to_com, true);
        break;
      case Joint::Type::Fixed:
        mb->setupFixed(i, m, p.inertia, p.parent, p.rot_parent_to_this, p.parent_com_to_pivot, p.pivot_to_com);
        break;
    }
  }
  mb->finalizeMultiDof();
  return mb;
}

}  // namespace

// Everything here is fresh per episode. The collision configuration (the collision algorithms and the memory
// pools for manifolds and algorithms) is not: it is built once per Scene, since filling its pools took as long as
// two env steps, and it holds nothing an episode's results depend on.
struct Scene::World {
  explicit World(btCollisionConfiguration *config)
      : dispatcher(config), world(&dispatcher, &broadphase, &solver, config) {}
  btCollisionDispatcher dispatcher;
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  btMultiBodyDynamicsWorld world;
  std::unique_ptr<btMultiBody> robot;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;
  std::vector<btMultiBodyJointMotor *> arm_motors, finger_motors;
  std::unique_ptr<btRigidBody> floor, table, object;

  ~World() {
    for (auto &c : constraints) world.removeMultiBodyConstraint(c.get());
    if (robot) world.removeMultiBody(robot.get());
    for (auto &c : colliders) world.removeCollisionObject(c.get());
    if (object) world.removeRigidBody(object.get());
    if (table) world.removeRigidBody(table.get());
    if (floor) world.removeRigidBody(floor.get());
  }

  // A motor on `link`, bounded by the joint's effort (as an impulse per substep) and its velocity limit.
  btMultiBodyJointMotor *add_motor(int link, const LinkPlan &p, double substep) {
    auto m = std::make_unique<btMultiBodyJointMotor>(robot.get(), link, btScalar(0), btScalar(p.effort * substep));
    if (p.velocity > 0) m->setRhsClamp(btScalar(p.velocity));
    btMultiBodyJointMotor *out = m.get();
    world.addMultiBodyConstraint(out);
    constraints.push_back(std::move(m));
    return out;
  }
};

Scene::~Scene() = default;
void Scene::WorldDeleter::operator()(World *w) const { delete w; }

void Scene::start(const SceneStart &s) {
  world_.reset();  // the old world goes first: it refers to the shapes
  std::unique_ptr<World, WorldDeleter> w(new World(config_.get()));
  w->world.setGravity(btVector3(0, 0, btScalar(-9.81)));
  btContactSolverInfo &info = w->world.getSolverInfo();
  info.m_numIterations = 10;  // the solver's sweeps per substep: enough for the motors and contacts here
  add_robot(*w, s);
  add_motors(*w);
  add_bodies(*w, s.object_pos);
  world_ = std::move(w);
  set_targets(s.arm_q, ArmVector::Zero(), Eigen::Vector2d::Constant(s.finger_q));
}

void Scene::add_robot(World &w, const SceneStart &s) const {
  w.robot = make_multibody(plan_);
  btMultiBody *mb = w.robot.get();
  mb->setBaseWorldTransform(bt(spec_.robot_base));
  mb->setHasSelfCollision(false);
  mb->setLinearDamping(0.0f);
  mb->setAngularDamping(0.0f);
  mb->setCanSleep(false);
  for (size_t k = 0; k < arm_links_.size(); ++k)
    mb->setJointPos(arm_links_[k], btScalar(s.arm_q[static_cast<Eigen::Index>(k)]));
  for (int f : finger_links_) mb->setJointPos(f, btScalar(s.finger_q));
  w.world.addMultiBody(mb);

  btAlignedObjectArray<btQuaternion> world_to_local;
  btAlignedObjectArray<btVector3> local_origin;
  mb->forwardKinematics(world_to_local, local_origin);
  if (base_shape_) {
    auto c = std::make_unique<btMultiBodyLinkCollider>(mb, -1);
    c->setCollisionShape(base_shape_);
    c->setFriction(btScalar(kRobotFriction));
    c->setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
    mb->setBaseCollider(c.get());
    w.world.addCollisionObject(c.get(), kStaticGroup, btBroadphaseProxy::AllFilter ^ kStaticGroup);
    w.colliders.push_back(std::move(c));
  }
  for (int i = 0; i < static_cast<int>(plan_.size()); ++i) {
    if (!plan_[i].shape) continue;
    auto c = std::make_unique<btMultiBodyLinkCollider>(mb, i);
    c->setCollisionShape(plan_[i].shape);
    c->setFriction(btScalar(kRobotFriction));
    mb->getLink(i).m_collider = c.get();
    w.world.addCollisionObject(c.get(), kDynamicGroup, btBroadphaseProxy::AllFilter);
    w.colliders.push_back(std::move(c));
  }
  mb->updateCollisionObjectWorldTransforms(world_to_local, local_origin);
}

// The arm's motors follow the IK targets, the fingers' a commanded opening within their joint limits.
void Scene::add_motors(World &w) const {
  for (int link : arm_links_) w.arm_motors.push_back(w.add_motor(link, plan_[link], spec_.substep));
  for (size_t k = 0; k < finger_links_.size(); ++k) {
    const int link = finger_links_[k];
    w.finger_motors.push_back(w.add_motor(link, plan_[link], spec_.substep));
    auto lim = std::make_unique<btMultiBodyJointLimitConstraint>(w.robot.get(), link, btScalar(0),
                                                                 btScalar(finger_upper_[k]));
    w.world.addMultiBodyConstraint(lim.get());
    w.constraints.push_back(std::move(lim));
  }
}

void Scene::add_bodies(World &w, const Eigen::Vector3d &object_pos) const {
  if (floor_shape_) {
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, floor_shape_);
    ci.m_startWorldTransform.setIdentity();
    ci.m_friction = btScalar(1.0);
    w.floor = std::make_unique<btRigidBody>(ci);
    // Only the object can reach the floor. A plane's bounding box is all of space, so a floor that also took the
    // robot's links would pair with each of them in the broadphase and cost a narrowphase test per substep.
    w.world.addRigidBody(w.floor.get(), kStaticGroup, kObjectBit);
  }
  {
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, table_shape_);
    ci.m_startWorldTransform.setIdentity();
    ci.m_startWorldTransform.setOrigin(bt(spec_.table_centre));
    ci.m_friction = btScalar(spec_.table_friction);
    w.table = std::make_unique<btRigidBody>(ci);
    w.world.addRigidBody(w.table.get(), kStaticGroup, btBroadphaseProxy::AllFilter ^ kStaticGroup);
  }
  if (object_shape_) {
    btVector3 inertia(0, 0, 0);
    object_shape_->calculateLocalInertia(btScalar(spec_.object_mass), inertia);
    btRigidBody::btRigidBodyConstructionInfo ci(btScalar(spec_.object_mass), nullptr, object_shape_, inertia);
    ci.m_startWorldTransform.setIdentity();
    ci.m_startWorldTransform.setOrigin(bt(object_pos));
    ci.m_friction = btScalar(spec_.object_friction);
    w.object = std::make_unique<btRigidBody>(ci);
    w.object->setActivationState(DISABLE_DEACTIVATION);
    w.world.addRigidBody(w.object.get(), kObjectGroup, btBroadphaseProxy::AllFilter);
  }
}

void Scene::set_targets(const ArmVector &arm_q, const ArmVector &arm_qd, const Eigen::Vector2d &finger_q) {
  // Motor row: v_next = kp * (q_target - q) / dt + v_target (Bullet's joint motor with kd = 1): the joint
  // closes its error with a time constant of dt / kp, here 5 substeps, bounded by effort and velocity.
  constexpr btScalar kp = 0.2f;
  for (size_t k = 0; k < world_->arm_motors.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    world_->arm_motors[k]->setPositionTarget(btScalar(arm_q[i]), kp);
    world_->arm_motors[k]->setVelocityTarget(btScalar(arm_qd[i]), 1.0f);
  }
  // A finger target past the joint's range would only press the finger into its limit: clip it to the range.
  for (size_t k = 0; k < world_->finger_motors.size(); ++k) {
    const double target = std::clamp(finger_q[static_cast<Eigen::Index>(k)], 0.0, finger_upper_[k]);
    world_->finger_motors[k]->setPositionTarget(btScalar(target), kp);
    world_->finger_motors[k]->setVelocityTarget(0, 1.0f);
  }
}

// maxSubSteps = 0: exactly one step of spec.substep, no interpolation or time accumulator.
void Scene::substep() { world_->world.stepSimulation(btScalar(spec_.substep), 0, btScalar(spec_.substep)); }

ArmVector Scene::arm_q() const {
  ArmVector q;
  for (size_t k = 0; k < arm_links_.size(); ++k)
    q[static_cast<Eigen::Index>(k)] = world_->robot->getJointPos(arm_links_[k]);
  return q;
}
ArmVector Scene::arm_qd() const {
  ArmVector q;
  for (size_t k = 0; k < arm_links_.size(); ++k)
    q[static_cast<Eigen::Index>(k)] = world_->robot->getJointVel(arm_links_[k]);
  return q;
}
Eigen::Vector2d Scene::finger_q() const {
  if (finger_links_.empty()) return Eigen::Vector2d::Zero();  // locked closed
  return {world_->robot->getJointPos(finger_links_[0]), world_->robot->getJointPos(finger_links_[1])};
}
Eigen::Vector2d Scene::finger_qd() const {
  if (finger_links_.empty()) return Eigen::Vector2d::Zero();
  return {world_->robot->getJointVel(finger_links_[0]), world_->robot->getJointVel(finger_links_[1])};
}
Eigen::Vector3d Scene::object_pos() const { return eig(world_->object->getCenterOfMassPosition()); }
Eigen::Matrix3d Scene::object_rot() const {
  const btMatrix3x3 &b = world_->object->getWorldTransform().getBasis();
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = b[r][c];
  return m;
}
Eigen::Vector3d Scene::object_velp() const { return eig(world_->object->getLinearVelocity()); }
Eigen::Vector3d Scene::object_velr() const { return eig(world_->object->getAngularVelocity()); }

}  // namespace aacher::bullet_fetch
