// The AUBO-i5 arm simulated in Simbody: the multibody system built from the robot model and the joint servos,
// checked with the capsule model of capsules.hpp. Used by the simbody_aubo plugin, the controller emulator and
// the tests, which drive the physics directly.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "aacher/robots/model.hpp"
#include "capsules.hpp"

namespace aacher::aubo {

struct SimOptions {
  std::string urdf;                   // path of aubo_i5.urdf
  double period = 0.05;               // control period, s: one env step
  std::string integrator = "rk_merson";  // "rk_merson" (error-controlled) or "semi_explicit_euler" (fixed step)
  double accuracy = 1e-3;             // rk_merson: relative accuracy
  double fixed_step = 0.002;          // semi_explicit_euler: step, s
  bool servo = true;                  // false: no joint torques at all, the arm moves under gravity alone
  double omega_p = 15;                // position loop bandwidth, 1/s
  double omega_v = 60;                // velocity loop bandwidth, 1/s
};

class AuboSim {
 public:
  explicit AuboSim(const SimOptions &options);  // throws robots::LoadError / std::runtime_error
  ~AuboSim();
  AuboSim(const AuboSim &) = delete;
  AuboSim &operator=(const AuboSim &) = delete;

  // Puts the arm at rest at q (time 0) with the servo targets at q; restarts the integrator.
  void set_state(const Joints &q);
  // The servo target for the next period: the target moves linearly from the last one to this over the
  // period (velocity feed-forward), as a robot controller interpolates servo set-points.
  void command(const Joints &target);
  // Integrates one control period.
  void advance();

  Joints q() const;
  Joints qdot() const;
  Joints target() const;
  double time() const;
  // Kinetic plus gravitational potential energy, J (conserved with the servos off).
  double energy() const;
  // The joint torques acting now, by inverse dynamics of the simulated motion (M udot + c - g), so a test sees
  // what the arm actually got rather than what the servo meant to give.
  Joints applied_torques() const;
  // "" when no capsule pair that may touch does, else "A with B" (link names, or "floor").
  std::string collision() const;
  // The same test for a configuration without touching the simulation state.
  std::string collision_at(const Joints &q) const;
  // World pose of a link (by name) in the current state.
  Eigen::Isometry3d link_pose(const std::string &link) const;

  const robots::RobotModel &model() const;
  const std::vector<Capsule> &capsules() const;
  // Capsule pairs tested against each other, and the candidate pairs left out because they already touch at
  // q = 0 (coarse-model overlaps, "A with B").
  size_t checked_pairs() const;
  const std::vector<std::string> &home_overlaps() const;
  Joints effort_limits() const;
  Joints velocity_limits() const;
  Joints lower_limits() const;
  Joints upper_limits() const;
  // Internal integrator steps taken since set_state (for the README's measurements).
  long long integrator_steps() const;

  struct Impl;  // opaque: keeps Simbody's headers out of this one

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace aacher::aubo
