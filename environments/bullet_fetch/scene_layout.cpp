// The immutable half of a Scene, built once from the robot model: the model's links merged into Bullet bodies,
// each body's frame and inertia, its collision shape, the links' layout for btMultiBody, and the shapes of the
// table, the floor and the object.
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btConvexHullShape.h>
#include <BulletCollision/CollisionShapes/btCylinderShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletCollision/CollisionShapes/btStaticPlaneShape.h>
#include <btBulletDynamicsCommon.h>

#include <Eigen/Eigenvalues>
#include <stdexcept>

#include "scene.hpp"
#include "scene_plan.hpp"

namespace aacher::bullet_fetch {
namespace {

using robots::Joint;
using robots::RobotModel;

// A link with no mass and no collision hanging off a fixed joint is a "site": a named frame, not a body.
bool is_site(const RobotModel &m, int link) {
  const robots::Link &l = m.links[link];
  return l.parent_joint >= 0 && m.joints[l.parent_joint].type == Joint::Type::Fixed && !l.has_inertial &&
         l.collisions.empty() && l.child_joints.empty();
}

// The model's links grouped into the bodies Bullet simulates.
struct Bodies {
  std::vector<int> body_of;               // per model link: its body, -1 for a site
  std::vector<std::vector<int>> members;  // per body: its model links; body 0 is the base
  std::vector<int> joint;                 // per body: the movable model joint that moves it, -1 for the base
};

// Links welded together by fixed joints (and the fingers, when locked) become one Bullet body: fewer links make
// every substep cheaper. Bodies are made in the model's topological joint order.
Bodies merge_welded_links(const RobotModel &model, bool lock_fingers) {
  Bodies b;
  b.body_of.assign(model.links.size(), -1);
  b.members = {{model.root_link}};
  b.joint = {-1};
  b.body_of[model.root_link] = 0;
  for (size_t j = 0; j < model.joints.size(); ++j) {
    const Joint &jt = model.joints[j];
    if (is_site(model, jt.child_link)) continue;
    const bool locked_finger = lock_fingers && jt.type == Joint::Type::Prismatic;
    if (jt.type == Joint::Type::Fixed || locked_finger) {
      b.body_of[jt.child_link] = b.body_of[jt.parent_link];
      b.members[b.body_of[jt.parent_link]].push_back(jt.child_link);
    } else {
      b.body_of[jt.child_link] = static_cast<int>(b.members.size());
      b.members.push_back({jt.child_link});
      b.joint.push_back(static_cast<int>(j));
    }
  }
  return b;
}

// A body's frame (its centre of mass and principal axes, in the root frame at q = 0), mass and principal moments.
struct BodyInertia {
  Eigen::Isometry3d frame = Eigen::Isometry3d::Identity();
  double mass = 0;
  Eigen::Vector3d moments = Eigen::Vector3d::Zero();
};

BodyInertia body_inertia(const RobotModel &model, const std::vector<Eigen::Isometry3d> &poses,
                         const std::vector<int> &links) {
  BodyInertia out;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  for (int l : links) {
    if (!model.links[l].has_inertial) continue;
    const double m = model.links[l].inertial.mass;
    out.mass += m;
    com += m * (poses[l] * model.links[l].inertial.origin).translation();
  }
  if (!(out.mass > 0))
    throw std::runtime_error(model.source_file + ": link '" + model.links[links[0]].name + "' moves but has no mass");
  com /= out.mass;
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();  // about com, in the root frame (parallel axis theorem)
  for (int l : links) {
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
  out.frame.linear() = axes;
  out.frame.translation() = com;
  out.moments = es.eigenvalues();
  return out;
}

std::unique_ptr<btCollisionShape> primitive_shape(const robots::Geometry &g) {
  switch (g.type) {
    case robots::Geometry::Type::Box:
      return std::make_unique<btBoxShape>(bt(Eigen::Vector3d(g.box_size / 2)));
    case robots::Geometry::Type::Sphere:
      return std::make_unique<btSphereShape>(btScalar(g.radius));
    case robots::Geometry::Type::Cylinder:
      return std::make_unique<btCylinderShapeZ>(
          btVector3(btScalar(g.radius), btScalar(g.radius), btScalar(g.length / 2)));
    case robots::Geometry::Type::Mesh: {
      auto hull = std::make_unique<btConvexHullShape>();
      for (const Eigen::Vector3f &v : g.mesh->vertices) hull->addPoint(btVector3(v.x(), v.y(), v.z()), false);
      hull->recalcLocalAabb();
      hull->setMargin(0.001f);  // a hull's margin grows it outwards: keep it thin
      return hull;
    }
  }
  throw std::logic_error("unknown geometry type");
}

// One compound shape of the links' collision geometry, in the body's frame; null when they have none. Every
// shape made goes into `shapes`, which owns it.
btCollisionShape *body_shape(const RobotModel &model, const std::vector<Eigen::Isometry3d> &poses,
                             const std::vector<int> &links, const Eigen::Isometry3d &frame,
                             std::vector<std::unique_ptr<btCollisionShape>> &shapes) {
  auto compound = std::make_unique<btCompoundShape>();
  for (int l : links) {
    for (const robots::Geometry &g : model.links[l].collisions) {
      std::unique_ptr<btCollisionShape> s = primitive_shape(g);
      compound->addChildShape(bt(Eigen::Isometry3d(frame.inverse() * poses[l] * g.origin)), s.get());
      shapes.push_back(std::move(s));
    }
  }
  if (compound->getNumChildShapes() == 0) return nullptr;
  btCollisionShape *out = compound.get();
  shapes.push_back(std::move(compound));
  return out;
}

// Body `child`'s link, moved by model joint `joint` from its parent body `parent` (Bullet link = body - 1).
LinkPlan plan_link(const Joint &jt, int joint, const Eigen::Isometry3d &child_pose, const BodyInertia &child,
                   const BodyInertia &parent, int parent_body) {
  LinkPlan lp;
  lp.model_joint = joint;
  lp.parent = parent_body - 1;  // the base is -1
  lp.type = jt.type;
  lp.mass = child.mass;
  lp.inertia = bt(child.moments);
  const Eigen::Matrix3d Rc = child.frame.linear(), Rp = parent.frame.linear();
  const Eigen::Vector3d pivot = child_pose.translation();
  lp.rot_parent_to_this = bt_quat(Rc.transpose() * Rp);
  lp.axis = bt(Eigen::Vector3d(Rc.transpose() * (child_pose.linear() * jt.axis)));
  lp.parent_com_to_pivot = bt(Eigen::Vector3d(Rp.transpose() * (pivot - parent.frame.translation())));
  lp.pivot_to_com = bt(Eigen::Vector3d(Rc.transpose() * (child.frame.translation() - pivot)));
  lp.effort = jt.effort;
  lp.velocity = jt.velocity;
  return lp;
}

}  // namespace

Scene::Scene(const RobotModel &model, const ArmChain &chain, const SceneSpec &spec)
    : spec_(spec), config_(std::make_unique<btDefaultCollisionConfiguration>()) {
  std::vector<double> zeros(model.movable_joints().size(), 0.0);
  const std::vector<Eigen::Isometry3d> poses = model.link_poses(zeros);  // q = 0, root frame = base frame
  const Bodies bodies = merge_welded_links(model, spec.lock_fingers);
  const size_t nb = bodies.members.size();
  std::vector<BodyInertia> inertia(nb, BodyInertia{poses[model.root_link]});  // the base keeps the root's frame
  for (size_t b = 1; b < nb; ++b) inertia[b] = body_inertia(model, poses, bodies.members[b]);

  for (size_t b = 1; b < nb; ++b) {
    const Joint &jt = model.joints[bodies.joint[b]];
    const int p = bodies.body_of[jt.parent_link];
    LinkPlan lp = plan_link(jt, bodies.joint[b], poses[jt.child_link], inertia[b], inertia[p], p);
    lp.shape = body_shape(model, poses, bodies.members[b], inertia[b].frame, shapes_);
    plan_.push_back(lp);
  }
  base_shape_ = body_shape(model, poses, bodies.members[0], inertia[0].frame, shapes_);

  for (int j : chain.joints) arm_links_.push_back(bodies.body_of[model.joints[j].child_link] - 1);
  int fingers = 0;
  for (const Joint &jt : model.joints) {
    if (jt.type != Joint::Type::Prismatic) continue;
    ++fingers;
    if (spec.lock_fingers) continue;
    finger_links_.push_back(bodies.body_of[jt.child_link] - 1);
    finger_upper_.push_back(jt.upper);
  }
  if (fingers != 2)
    throw std::runtime_error(model.source_file + ": expected two prismatic finger joints, found " +
                             std::to_string(fingers));
  make_static_shapes();
}

void Scene::make_static_shapes() {
  auto table = std::make_unique<btBoxShape>(bt(spec_.table_half));
  table_shape_ = table.get();
  shapes_.push_back(std::move(table));
  if (spec_.floor) {
    auto floor = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0));
    floor_shape_ = floor.get();
    shapes_.push_back(std::move(floor));
  }
  if (spec_.has_object) {
    std::unique_ptr<btCollisionShape> obj;
    if (spec_.cylinder)
      obj = std::make_unique<btCylinderShapeZ>(bt(spec_.object_half));
    else
      obj = std::make_unique<btBoxShape>(bt(spec_.object_half));
    object_shape_ = obj.get();
    shapes_.push_back(std::move(obj));
  }
}

}  // namespace aacher::bullet_fetch
