#include "arm.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace aacher::bullet_fetch {

using robots::Joint;
using robots::RobotModel;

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

Eigen::Matrix3d gripper_down() { return Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix(); }

constexpr int kElbow = 3;  // elbow_flex in the arm's joint order (pan, lift, roll, elbow, roll, flex, roll)

// Damped-least-squares IK for position + orientation of the grip site, with the redundancy (elbow swivel)
// pulled towards `rest` in the null space. Starts from q and returns the refined joint vector.
ArmVector solve_ik(const ArmChain &chain, const Eigen::Isometry3d &base, ArmVector q, const Eigen::Vector3d &pos,
                   const Eigen::Matrix3d &rot, const ArmVector &rest, int iterations) {
  // The elbow stays bent (>= 0.15 rad) so the solution never passes through the straight-arm singularity
  // and flips between elbow-up and elbow-down when a target is out of reach.
  ArmVector lower = chain.lower, upper = chain.upper;
  lower[kElbow] = std::max(lower[kElbow], 0.15);
  ArmJacobian J;
  constexpr double lambda2 = 1e-3;  // damping: bounded steps near singularities and unreachable targets
  for (int it = 0; it < iterations; ++it) {
    const Eigen::Isometry3d t = chain.forward(q, base, &J);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = pos - t.translation();
    const Eigen::AngleAxisd err(rot * t.linear().transpose());
    e.tail<3>() = err.angle() * err.axis();
    const Eigen::Matrix<double, 6, 6> A = J * J.transpose() + lambda2 * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> solver(A);
    // dq = J+ e + (I - J+ J) z with J+ = J^T (J J^T + lambda^2 I)^-1; z pulls the posture towards rest.
    const ArmVector z = 0.2 * (rest - q);
    const Eigen::Matrix<double, 6, 1> Jz = J * z;
    const ArmVector dq = J.transpose() * solver.solve(e) + z - J.transpose() * solver.solve(Jz);
    q = (q + dq).cwiseMax(lower).cwiseMin(upper);
    if (e.norm() < 1e-7) break;
  }
  return q;
}

}  // namespace aacher::bullet_fetch
