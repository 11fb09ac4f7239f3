#include "fetch_sim.hpp"

#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/CollisionShapes/btCylinderShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletCollision/CollisionShapes/btStaticPlaneShape.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <btBulletDynamicsCommon.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace aacher::bullet_fetch {
namespace {

using robots::Joint;
using robots::RobotModel;

btVector3 bt(const Eigen::Vector3d &v) { return btVector3(btScalar(v.x()), btScalar(v.y()), btScalar(v.z())); }
Eigen::Vector3d eig(const btVector3 &v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }
btQuaternion bt_quat(const Eigen::Matrix3d &m) {
  const Eigen::Quaterniond q(m);
  return btQuaternion(btScalar(q.x()), btScalar(q.y()), btScalar(q.z()), btScalar(q.w()));
}
btTransform bt(const Eigen::Isometry3d &t) {
  return btTransform(bt_quat(t.linear()), bt(Eigen::Vector3d(t.translation())));
}

// A link with no mass and no collision hanging off a fixed joint is a "site": a named frame, not a body.
bool is_site(const RobotModel &m, int link) {
  const robots::Link &l = m.links[link];
  return l.parent_joint >= 0 && m.joints[l.parent_joint].type == Joint::Type::Fixed && !l.has_inertial &&
         l.collisions.empty() && l.child_joints.empty();
}

constexpr int kStaticGroup = btBroadphaseProxy::StaticFilter;
constexpr int kDynamicGroup = btBroadphaseProxy::DefaultFilter;
constexpr int kObjectBit = btBroadphaseProxy::DebrisFilter;  // the object alone carries it: the floor's mask
constexpr int kObjectGroup = kDynamicGroup | kObjectBit;
constexpr double kRobotFriction = 1.0;

}  // namespace

Eigen::Isometry3d ArmChain::forward(const ArmVector &q, const Eigen::Isometry3d &base, ArmJacobian *J) const {
  Eigen::Isometry3d t = base;
  // Each moving joint's origin and axis in the world (make_chain checked there are kArmDof): no allocation, as
  // this runs about ten times per env step (the IK's iterations and the observation).
  std::array<Eigen::Vector3d, kArmDof> origins, axes;
  std::array<bool, kArmDof> prism{};
  size_t n = 0;
  for (const Step &s : steps) {
    t = t * s.origin;
    if (s.q_index < 0) continue;
    const Eigen::Vector3d a = t.linear() * s.axis;
    origins[n] = t.translation();
    axes[n] = a;
    prism[n++] = s.prismatic;
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    if (s.prismatic)
      motion.translation() = q[s.q_index] * s.axis;
    else
      motion.linear() = Eigen::AngleAxisd(q[s.q_index], s.axis).toRotationMatrix();
    t = t * motion;
  }
  t = t * site;
  if (J) {
    J->setZero();
    for (size_t k = 0; k < n; ++k) {
      if (prism[k]) {
        J->block<3, 1>(0, k) = axes[k];
      } else {
        J->block<3, 1>(0, k) = axes[k].cross(t.translation() - origins[k]);
        J->block<3, 1>(3, k) = axes[k];
      }
    }
  }
  return t;
}

ArmChain make_chain(const RobotModel &model, const std::string &site_link) {
  const int site = model.link_index(site_link);
  if (site < 0) throw std::runtime_error(model.source_file + ": no link '" + site_link + "'");
  std::vector<int> path;  // joints from the site back to the root
  for (int l = site; model.links[l].parent_joint >= 0; l = model.joints[model.links[l].parent_joint].parent_link)
    path.push_back(model.links[l].parent_joint);
  ArmChain c;
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    const Joint &j = model.joints[*it];
    ArmChain::Step s{j.origin, j.axis, -1, j.type == Joint::Type::Prismatic};
    if (j.type != Joint::Type::Fixed) {
      s.q_index = static_cast<int>(c.joints.size());
      c.joints.push_back(*it);
    }
    c.steps.push_back(s);
  }
  if (c.joints.size() != kArmDof)
    throw std::runtime_error(model.source_file + ": expected " + std::to_string(kArmDof) +
                             " moving joints from the root to '" + site_link + "', found " +
                             std::to_string(c.joints.size()));
  const Eigen::Index n = kArmDof;
  for (Eigen::Index k = 0; k < n; ++k) {
    const Joint &j = model.joints[c.joints[k]];
    c.lower[k] = j.has_limits ? j.lower : -std::numeric_limits<double>::infinity();
    c.upper[k] = j.has_limits ? j.upper : std::numeric_limits<double>::infinity();
  }
  return c;
}

// One Bullet link's layout, computed once from the model (all frames at q = 0, in the root frame).
struct Scene::LinkPlan {
  int model_joint = -1;
  int parent = -1;  // Bullet index, -1 = base
  Joint::Type type = Joint::Type::Fixed;
  double mass = 0;
  btVector3 inertia;
  btQuaternion rot_parent_to_this;
  btVector3 axis, parent_com_to_pivot, pivot_to_com;
  btCollisionShape *shape = nullptr;  // a compound in the link's COM frame, or null
  double effort = 0, velocity = 0;
};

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
};

Scene::Scene(const RobotModel &model, const ArmChain &chain, const SceneSpec &spec)
    : spec_(spec), config_(std::make_unique<btDefaultCollisionConfiguration>()) {
  // Links welded together by fixed joints (and the fingers, when locked) become one Bullet body: fewer links
  // make every substep cheaper. Bodies are built in the model's topological joint order; body 0 is the base.
  std::vector<double> zeros(model.movable_joints().size(), 0.0);
  const std::vector<Eigen::Isometry3d> poses = model.link_poses(zeros);  // q = 0, root frame = base frame
  std::vector<int> body_of(model.links.size(), -1);
  std::vector<std::vector<int>> members{{model.root_link}};
  std::vector<int> body_joint{-1};  // the movable joint that moves each body
  body_of[model.root_link] = 0;
  for (size_t j = 0; j < model.joints.size(); ++j) {
    const Joint &jt = model.joints[j];
    if (is_site(model, jt.child_link)) continue;
    const bool locked_finger = spec.lock_fingers && jt.type == Joint::Type::Prismatic;
    if (jt.type == Joint::Type::Fixed || locked_finger) {
      body_of[jt.child_link] = body_of[jt.parent_link];
      members[body_of[jt.parent_link]].push_back(jt.child_link);
    } else {
      body_of[jt.child_link] = static_cast<int>(members.size());
      members.push_back({jt.child_link});
      body_joint.push_back(static_cast<int>(j));
    }
  }

  // Each body's frame: its centre of mass and principal axes (the base keeps the root link's frame).
  const size_t nb = members.size();
  std::vector<Eigen::Isometry3d> frame(nb, poses[model.root_link]);
  std::vector<double> mass(nb, 0.0);
  std::vector<Eigen::Vector3d> inertia_diag(nb, Eigen::Vector3d::Zero());
  for (size_t b = 1; b < nb; ++b) {
    Eigen::Vector3d com = Eigen::Vector3d::Zero();
    for (int l : members[b]) {
      if (!model.links[l].has_inertial) continue;
      const double m = model.links[l].inertial.mass;
      mass[b] += m;
      com += m * (poses[l] * model.links[l].inertial.origin).translation();
    }
    if (!(mass[b] > 0))
      throw std::runtime_error(model.source_file + ": link '" + model.links[members[b][0]].name +
                               "' moves but has no mass");
    com /= mass[b];
    Eigen::Matrix3d I = Eigen::Matrix3d::Zero();  // about com, in the root frame (parallel axis theorem)
    for (int l : members[b]) {
      if (!model.links[l].has_inertial) continue;
      const robots::Inertial &in = model.links[l].inertial;
      const Eigen::Isometry3d c = poses[l] * in.origin;
      const Eigen::Vector3d r = c.translation() - com;
      I += c.linear() * in.inertia * c.linear().transpose() +
           in.mass * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
    Eigen::Matrix3d axes = es.eigenvectors();
    if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
    frame[b].linear() = axes;
    frame[b].translation() = com;
    inertia_diag[b] = es.eigenvalues();
  }

  // One compound shape per body, in the body's frame.
  auto make_shape = [&](size_t b) -> btCollisionShape * {
    auto compound = std::make_unique<btCompoundShape>();
    for (int l : members[b]) {
      for (const robots::Geometry &g : model.links[l].collisions) {
        std::unique_ptr<btCollisionShape> s;
        switch (g.type) {
          case robots::Geometry::Type::Box:
            s = std::make_unique<btBoxShape>(bt(Eigen::Vector3d(g.box_size / 2)));
            break;
          case robots::Geometry::Type::Sphere:
            s = std::make_unique<btSphereShape>(btScalar(g.radius));
            break;
          case robots::Geometry::Type::Cylinder:
            s = std::make_unique<btCylinderShapeZ>(
                btVector3(btScalar(g.radius), btScalar(g.radius), btScalar(g.length / 2)));
            break;
          case robots::Geometry::Type::Mesh: {
            auto hull = std::make_unique<btConvexHullShape>();
            for (const Eigen::Vector3f &v : g.mesh->vertices) hull->addPoint(btVector3(v.x(), v.y(), v.z()), false);
            hull->recalcLocalAabb();
            hull->setMargin(0.001f);  // a hull's margin grows it outwards: keep it thin
            s = std::move(hull);
            break;
          }
        }
        compound->addChildShape(bt(Eigen::Isometry3d(frame[b].inverse() * poses[l] * g.origin)), s.get());
        shapes_.push_back(std::move(s));
      }
    }
    if (compound->getNumChildShapes() == 0) return nullptr;
    btCollisionShape *out = compound.get();
    shapes_.push_back(std::move(compound));
    return out;
  };

  for (size_t b = 1; b < nb; ++b) {
    const Joint &jt = model.joints[body_joint[b]];
    const int p = body_of[jt.parent_link];
    LinkPlan lp;
    lp.model_joint = body_joint[b];
    lp.parent = p - 1;  // Bullet link index = body - 1; the base is -1
    lp.type = jt.type;
    lp.mass = mass[b];
    lp.inertia = bt(inertia_diag[b]);
    const Eigen::Matrix3d Rc = frame[b].linear(), Rp = frame[p].linear();
    const Eigen::Vector3d pivot = poses[jt.child_link].translation();
    lp.rot_parent_to_this = bt_quat(Rc.transpose() * Rp);
    lp.axis = bt(Eigen::Vector3d(Rc.transpose() * (poses[jt.child_link].linear() * jt.axis)));
    lp.parent_com_to_pivot = bt(Eigen::Vector3d(Rp.transpose() * (pivot - frame[p].translation())));
    lp.pivot_to_com = bt(Eigen::Vector3d(Rc.transpose() * (frame[b].translation() - pivot)));
    lp.shape = make_shape(b);
    lp.effort = jt.effort;
    lp.velocity = jt.velocity;
    plan_.push_back(lp);
  }
  base_shape_ = make_shape(0);

  for (size_t k = 0; k < chain.joints.size(); ++k)
    arm_links_.push_back(body_of[model.joints[chain.joints[k]].child_link] - 1);
  int fingers = 0;
  for (const Joint &jt : model.joints) {
    if (jt.type != Joint::Type::Prismatic) continue;
    ++fingers;
    if (spec.lock_fingers) continue;
    finger_links_.push_back(body_of[jt.child_link] - 1);
    finger_upper_.push_back(jt.upper);
  }
  if (fingers != 2)
    throw std::runtime_error(model.source_file + ": expected two prismatic finger joints, found " +
                             std::to_string(fingers));

  auto table = std::make_unique<btBoxShape>(bt(spec.table_half));
  table_shape_ = table.get();
  shapes_.push_back(std::move(table));
  if (spec.floor) {
    auto floor = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0));
    floor_shape_ = floor.get();
    shapes_.push_back(std::move(floor));
  }
  if (spec.has_object) {
    std::unique_ptr<btCollisionShape> obj;
    if (spec.cylinder)
      obj = std::make_unique<btCylinderShapeZ>(bt(spec.object_half));
    else
      obj = std::make_unique<btBoxShape>(bt(spec.object_half));
    object_shape_ = obj.get();
    shapes_.push_back(std::move(obj));
  }
}

Scene::~Scene() = default;

void Scene::start(const SceneStart &s) {
  world_.reset();  // the old world goes first: it refers to the shapes
  auto w = std::make_unique<World>(config_.get());
  w->world.setGravity(btVector3(0, 0, btScalar(-9.81)));
  btContactSolverInfo &info = w->world.getSolverInfo();
  info.m_numIterations = 10;  // the solver's sweeps per substep: enough for the motors and contacts here

  // The robot.
  const int n = static_cast<int>(plan_.size());
  w->robot = std::make_unique<btMultiBody>(n, btScalar(0), btVector3(0, 0, 0), true, false);
  btMultiBody *mb = w->robot.get();
  for (int i = 0; i < n; ++i) {
    const LinkPlan &p = plan_[i];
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
  mb->setBaseWorldTransform(bt(spec_.robot_base));
  mb->setHasSelfCollision(false);
  mb->setLinearDamping(0.0f);
  mb->setAngularDamping(0.0f);
  mb->setCanSleep(false);
  for (size_t k = 0; k < arm_links_.size(); ++k)
    mb->setJointPos(arm_links_[k], btScalar(s.arm_q[static_cast<Eigen::Index>(k)]));
  for (int f : finger_links_) mb->setJointPos(f, btScalar(s.finger_q));
  w->world.addMultiBody(mb);

  btAlignedObjectArray<btQuaternion> world_to_local;
  btAlignedObjectArray<btVector3> local_origin;
  mb->forwardKinematics(world_to_local, local_origin);
  if (base_shape_) {
    auto c = std::make_unique<btMultiBodyLinkCollider>(mb, -1);
    c->setCollisionShape(base_shape_);
    c->setFriction(btScalar(kRobotFriction));
    c->setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
    mb->setBaseCollider(c.get());
    w->world.addCollisionObject(c.get(), kStaticGroup, btBroadphaseProxy::AllFilter ^ kStaticGroup);
    w->colliders.push_back(std::move(c));
  }
  for (int i = 0; i < n; ++i) {
    if (!plan_[i].shape) continue;
    auto c = std::make_unique<btMultiBodyLinkCollider>(mb, i);
    c->setCollisionShape(plan_[i].shape);
    c->setFriction(btScalar(kRobotFriction));
    mb->getLink(i).m_collider = c.get();
    w->world.addCollisionObject(c.get(), kDynamicGroup, btBroadphaseProxy::AllFilter);
    w->colliders.push_back(std::move(c));
  }
  mb->updateCollisionObjectWorldTransforms(world_to_local, local_origin);

  // Motors: the arm's follow the IK targets, the fingers' a commanded opening. Each is bounded by the joint's
  // effort (as an impulse per substep) and its velocity limit.
  for (size_t k = 0; k < arm_links_.size(); ++k) {
    const LinkPlan &p = plan_[arm_links_[k]];
    auto m =
        std::make_unique<btMultiBodyJointMotor>(mb, arm_links_[k], btScalar(0), btScalar(p.effort * spec_.substep));
    if (p.velocity > 0) m->setRhsClamp(btScalar(p.velocity));
    w->arm_motors.push_back(m.get());
    w->world.addMultiBodyConstraint(m.get());
    w->constraints.push_back(std::move(m));
  }
  for (size_t k = 0; k < finger_links_.size(); ++k) {
    const LinkPlan &p = plan_[static_cast<size_t>(finger_links_[k])];
    auto m =
        std::make_unique<btMultiBodyJointMotor>(mb, finger_links_[k], btScalar(0), btScalar(p.effort * spec_.substep));
    if (p.velocity > 0) m->setRhsClamp(btScalar(p.velocity));
    w->finger_motors.push_back(m.get());
    w->world.addMultiBodyConstraint(m.get());
    w->constraints.push_back(std::move(m));
    auto lim = std::make_unique<btMultiBodyJointLimitConstraint>(mb, finger_links_[k], btScalar(0),
                                                                 btScalar(finger_upper_[k]));
    w->world.addMultiBodyConstraint(lim.get());
    w->constraints.push_back(std::move(lim));
  }

  // Floor, table and object.
  if (floor_shape_) {
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, floor_shape_);
    ci.m_startWorldTransform.setIdentity();
    ci.m_friction = btScalar(1.0);
    w->floor = std::make_unique<btRigidBody>(ci);
    // Only the object can reach the floor. A plane's bounding box is all of space, so a floor that also took the
    // robot's links would pair with each of them in the broadphase and cost a narrowphase test per substep.
    w->world.addRigidBody(w->floor.get(), kStaticGroup, kObjectBit);
  }
  {
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, table_shape_);
    ci.m_startWorldTransform.setIdentity();
    ci.m_startWorldTransform.setOrigin(bt(spec_.table_centre));
    ci.m_friction = btScalar(spec_.table_friction);
    w->table = std::make_unique<btRigidBody>(ci);
    w->world.addRigidBody(w->table.get(), kStaticGroup, btBroadphaseProxy::AllFilter ^ kStaticGroup);
  }
  if (object_shape_) {
    btVector3 inertia(0, 0, 0);
    object_shape_->calculateLocalInertia(btScalar(spec_.object_mass), inertia);
    btRigidBody::btRigidBodyConstructionInfo ci(btScalar(spec_.object_mass), nullptr, object_shape_, inertia);
    ci.m_startWorldTransform.setIdentity();
    ci.m_startWorldTransform.setOrigin(bt(s.object_pos));
    ci.m_friction = btScalar(spec_.object_friction);
    w->object = std::make_unique<btRigidBody>(ci);
    w->object->setActivationState(DISABLE_DEACTIVATION);
    w->world.addRigidBody(w->object.get(), kObjectGroup, btBroadphaseProxy::AllFilter);
  }
  world_ = std::move(w);
  set_targets(s.arm_q, ArmVector::Zero(), Eigen::Vector2d::Constant(s.finger_q));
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
