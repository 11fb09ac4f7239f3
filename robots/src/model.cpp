// RobotModel's lookups and forward kinematics.
#include <stdexcept>

#include "aacher/robots/model.hpp"

namespace aacher::robots {

int RobotModel::link_index(const std::string &n) const {
  for (size_t i = 0; i < links.size(); ++i)
    if (links[i].name == n) return static_cast<int>(i);
  return -1;
}

int RobotModel::joint_index(const std::string &n) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == n) return static_cast<int>(i);
  return -1;
}

std::vector<int> RobotModel::movable_joints() const {
  std::vector<int> out;
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].type != Joint::Type::Fixed) out.push_back(static_cast<int>(i));
  return out;
}

std::vector<Eigen::Isometry3d> RobotModel::link_poses(const std::vector<double> &q,
                                                      const Eigen::Isometry3d &base) const {
  const std::vector<int> movable = movable_joints();
  if (q.size() != movable.size())
    throw std::invalid_argument("link_poses: expected " + std::to_string(movable.size()) + " joint positions, got " +
                                std::to_string(q.size()));
  std::vector<double> qj(joints.size(), 0.0);
  for (size_t k = 0; k < movable.size(); ++k) qj[movable[k]] = q[k];
  std::vector<Eigen::Isometry3d> poses(links.size(), Eigen::Isometry3d::Identity());
  poses[root_link] = base;
  for (size_t j = 0; j < joints.size(); ++j) {
    const Joint &jt = joints[j];
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    if (jt.type == Joint::Type::Revolute || jt.type == Joint::Type::Continuous)
      motion.linear() = Eigen::AngleAxisd(qj[j], jt.axis).toRotationMatrix();
    else if (jt.type == Joint::Type::Prismatic)
      motion.translation() = qj[j] * jt.axis;
    poses[jt.child_link] = poses[jt.parent_link] * jt.origin * motion;
  }
  return poses;
}

}  // namespace aacher::robots
