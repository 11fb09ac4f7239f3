#include "capsules.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "aacher/plugin.hpp"
#include "aacher/robots/data_dir.hpp"

namespace aacher::aubo {

const char *default_urdf() {
  static const std::string path = robots::data_dir(sdk::this_library_file()) + "/robots/aubo_i5/aubo_i5.urdf";
  return path.c_str();
}

std::string urdf_file(const std::string &setting) { return robots::data_file(setting, sdk::this_library_file()); }

namespace {

Capsule covering_capsule(const std::vector<Eigen::Vector3d> &points) {
  Capsule c;
  if (points.empty()) throw std::runtime_error("collision mesh without vertices");
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto &p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto &p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d axis = eig.eigenvectors().col(2);  // largest spread
  double tmin = INFINITY, tmax = -INFINITY, rmax = 0;
  for (const auto &p : points) {
    const double t = (p - mean).dot(axis);
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    rmax = std::max(rmax, (p - mean - t * axis).norm());
  }
  double a = tmin + rmax, b = tmax - rmax;  // exact for a capsule-shaped mesh
  if (a > b) a = b = 0.5 * (tmin + tmax);
  c.p0 = mean + a * axis;
  c.p1 = mean + b * axis;
  c.radius = 0;
  for (const auto &p : points) c.radius = std::max(c.radius, segment_distance(p, p, c.p0, c.p1));  // covers all
  return c;
}

// The rigid group of every link: the root is group 0, each moving joint starts a new one. parent[g] is the group
// that group g hangs from (-1 for the root).
std::vector<int> link_groups(const robots::RobotModel &model, const std::vector<int> &moving, std::vector<int> &parent) {
  std::vector<int> group(model.links.size(), -1);
  parent = {-1};
  group[model.root_link] = 0;
  for (int ji = 0; ji < static_cast<int>(model.joints.size()); ++ji) {
    const robots::Joint &joint = model.joints[ji];
    if (std::find(moving.begin(), moving.end(), ji) != moving.end()) {
      group[joint.child_link] = static_cast<int>(parent.size());
      parent.push_back(group[joint.parent_link]);
    } else {
      group[joint.child_link] = group[joint.parent_link];
    }
  }
  return group;
}

}  // namespace

double segment_distance(const Eigen::Vector3d &p0, const Eigen::Vector3d &p1, const Eigen::Vector3d &q0,
                        const Eigen::Vector3d &q1) {
  // Closest points of two segments, clamping the line parameters (Ericson, Real-Time Collision Detection 5.1.9).
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double eps = 1e-12;
  double s = 0, t = 0;
  if (a <= eps && e <= eps) return r.norm();
  if (a <= eps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= eps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > eps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

Capsule fit_capsule(const robots::Geometry &g) {
  Capsule c;
  switch (g.type) {
    case robots::Geometry::Type::Mesh: {
      if (!g.mesh) throw std::runtime_error("collision mesh '" + g.mesh_file + "' was not loaded");
      std::vector<Eigen::Vector3d> pts;
      pts.reserve(g.mesh->vertices.size());
      for (const auto &v : g.mesh->vertices) pts.push_back(g.origin * v.cast<double>());
      return covering_capsule(pts);
    }
    case robots::Geometry::Type::Sphere:
      c.p0 = c.p1 = g.origin.translation();
      c.radius = g.radius;
      return c;
    case robots::Geometry::Type::Cylinder:
      c.p0 = g.origin * Eigen::Vector3d(0, 0, -0.5 * g.length);
      c.p1 = g.origin * Eigen::Vector3d(0, 0, 0.5 * g.length);
      c.radius = g.radius;
      return c;
    case robots::Geometry::Type::Box: {
      int k;
      const Eigen::Vector3d h = 0.5 * g.box_size;
      h.maxCoeff(&k);
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e(k) = h(k);
      c.p0 = g.origin * (-e);
      c.p1 = g.origin * e;
      Eigen::Vector3d rest = h;
      rest(k) = 0;
      c.radius = rest.norm();
      return c;
    }
  }
  throw std::runtime_error("unknown geometry type");
}

CapsuleModel::CapsuleModel(const robots::RobotModel &model, const std::vector<int> &moving,
                           const std::vector<Eigen::Isometry3d> &home) {
  if (home.size() != model.links.size()) throw std::invalid_argument("CapsuleModel: one home pose per link");
  std::vector<int> parent_group;
  const std::vector<int> group = link_groups(model, moving, parent_group);
  for (const robots::Link &link : model.links) link_names_.push_back(link.name);
  for (int l = 0; l < static_cast<int>(model.links.size()); ++l) {
    for (const robots::Geometry &g : model.links[l].collisions) {
      Capsule c = fit_capsule(g);
      c.link = l;
      c.group = group[l];
      capsules_.push_back(c);
    }
  }
  world_.resize(capsules_.size());
  for (size_t k = 0; k < capsules_.size(); ++k)
    world_[k] = {home[capsules_[k].link] * capsules_[k].p0, home[capsules_[k].link] * capsules_[k].p1};
  for (int a = 0; a < static_cast<int>(capsules_.size()); ++a) {
    if (capsules_[a].group != 0) floor_checked_.push_back(a);
    for (int b = a + 1; b < static_cast<int>(capsules_.size()); ++b) {
      const int ga = capsules_[a].group, gb = capsules_[b].group;
      if (ga == gb || parent_group[ga] == gb || parent_group[gb] == ga) continue;  // across one joint: touching
      const double gap = segment_distance(world_[a].first, world_[a].second, world_[b].first, world_[b].second);
      if (gap > capsules_[a].radius + capsules_[b].radius)
        pairs_.push_back({a, b});
      else
        home_overlaps_.push_back(link_names_[capsules_[a].link] + " with " + link_names_[capsules_[b].link]);
    }
  }
}

bool CapsuleModel::touch(int a, int b) const {
  return segment_distance(world_[a].first, world_[a].second, world_[b].first, world_[b].second) <
         capsules_[a].radius + capsules_[b].radius;
}

std::string CapsuleModel::check(const std::vector<Eigen::Isometry3d> &poses) const {
  for (size_t k = 0; k < capsules_.size(); ++k) {
    const Eigen::Isometry3d &x = poses[capsules_[k].link];
    world_[k] = {x * capsules_[k].p0, x * capsules_[k].p1};
  }
  for (const auto &[a, b] : pairs_)
    if (touch(a, b)) return link_names_[capsules_[a].link] + " with " + link_names_[capsules_[b].link];
  for (int k : floor_checked_) {
    if (std::min(world_[k].first.z(), world_[k].second.z()) - capsules_[k].radius < 0)
      return link_names_[capsules_[k].link] + " with floor";
  }
  return "";
}

namespace {

int arm_joint(const robots::RobotModel &model, int k) {
  if (k < 0 || k >= kArmJoints) throw std::invalid_argument("arm joint index " + std::to_string(k) + " is not 0..5");
  const int ji = model.joint_index(kArmJointNames[k]);
  if (ji < 0) throw std::runtime_error(model.source_file + ": no joint named '" + kArmJointNames[k] + "'");
  return ji;
}

std::vector<int> moving_joints(const robots::RobotModel &model, const std::vector<int> &moving) {
  std::vector<int> out;
  for (int k : moving) out.push_back(arm_joint(model, k));
  return out;
}

std::vector<Eigen::Isometry3d> home_poses(const robots::RobotModel &model) {
  return model.link_poses(std::vector<double>(model.movable_joints().size(), 0.0));
}

}  // namespace

ArmCollisions::ArmCollisions(const std::string &urdf, const std::vector<int> &moving)
    : ArmCollisions(robots::load_urdf(urdf), moving) {}

ArmCollisions::ArmCollisions(robots::RobotModel model, const std::vector<int> &moving)
    : model_(std::move(model)), capsules_(model_, moving_joints(model_, moving), home_poses(model_)) {
  const std::vector<int> movable = model_.movable_joints();
  for (int k = 0; k < kArmJoints; ++k) {
    const auto it = std::find(movable.begin(), movable.end(), arm_joint(model_, k));
    if (it == movable.end()) throw std::runtime_error(model_.source_file + ": joint '" + kArmJointNames[k] + "' is fixed");
    movable_index_[k] = static_cast<int>(it - movable.begin());
  }
  q_.assign(movable.size(), 0.0);
}

std::string ArmCollisions::at(const ArmJoints &q) const {
  for (int k = 0; k < kArmJoints; ++k) q_[movable_index_[k]] = q[k];
  return capsules_.check(model_.link_poses(q_));
}

}  // namespace aacher::aubo
