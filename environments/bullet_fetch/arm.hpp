// The arm's kinematics, engine-free: the chain from the robot's root to the grip site (forward kinematics and
// Jacobian) and the damped-least-squares IK that turns a commanded grip pose into joint targets.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "aacher/robots/model.hpp"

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

// Gripper pointing down, fingers closing along world y: the gripper's x axis is world -z.
Eigen::Matrix3d gripper_down();

// Damped-least-squares IK for position + orientation of the grip site, with the redundancy (elbow swivel)
// pulled towards `rest` in the null space. Starts from q and returns the refined joint vector.
ArmVector solve_ik(const ArmChain &chain, const Eigen::Isometry3d &base, ArmVector q, const Eigen::Vector3d &pos,
                   const Eigen::Matrix3d &rot, const ArmVector &rest, int iterations);

}  // namespace aacher::bullet_fetch
