// The AUBO-i5's collision model without a physics engine: one capsule per collision geometry of the robot model,
// tested against each other and against the floor z = 0 for given link poses. The Simbody arm (aubo_sim) and the
// hardware bridge both check configurations with it. C++17, so aubo_sim.cpp (C++17 for Simbody) can include it.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "aacher/robots/model.hpp"
#include "joints.hpp"

namespace aacher::aubo {

// The robot description the plugins and the emulator load unless told otherwise: the one installed with the
// plugin or program that holds this code (in a build tree: the source tree's).
const char *default_urdf();
// The file a `urdf` setting names: a relative path from the working directory, else from the installed data
// folder (robots::data_file).
std::string urdf_file(const std::string &setting);

// A collision capsule: a segment p0-p1 (in its link's frame) swept by radius r.
struct Capsule {
  int link = -1;   // index into RobotModel::links
  int group = -1;  // links welded together share a group; group 0 is the ground (base)
  Eigen::Vector3d p0, p1;
  double radius = 0;
};

// One capsule covering a geometry (mesh: principal axis of its vertices; cylinder/box/sphere: its extents),
// expressed in the link frame.
Capsule fit_capsule(const robots::Geometry &geometry);

// Closest distance between segments [p0, p1] and [q0, q1].
double segment_distance(const Eigen::Vector3d &p0, const Eigen::Vector3d &p1, const Eigen::Vector3d &q0,
                        const Eigen::Vector3d &q1);

// The capsules of a robot model and the pairs that may touch. Links joined by joints that do not move form one
// rigid group; each moving joint starts a new group. Never tested: pairs inside a group, pairs across one moving
// joint (they always touch at the joint), the base against the floor, and pairs that already touch in the home
// pose (overlaps of the coarse model, as MoveIt's "default" disabled pairs).
class CapsuleModel {
 public:
  // moving: indices into model.joints; home: the world pose of every link in a pose known to be free.
  CapsuleModel(const robots::RobotModel &model, const std::vector<int> &moving,
               const std::vector<Eigen::Isometry3d> &home);

  // "" when no pair that may touch does, else "A with B" (link names, or "floor"), for the world pose of every
  // link (RobotModel::links order). Not thread-safe: it reuses a scratch buffer.
  std::string check(const std::vector<Eigen::Isometry3d> &poses) const;

  const std::vector<Capsule> &capsules() const { return capsules_; }
  size_t checked_pairs() const { return pairs_.size(); }
  // Candidate pairs left out because they touch in the home pose ("A with B").
  const std::vector<std::string> &home_overlaps() const { return home_overlaps_; }

 private:
  bool touch(int a, int b) const;
  std::vector<std::string> link_names_;
  std::vector<Capsule> capsules_;
  std::vector<std::pair<int, int>> pairs_;  // capsule pairs that may collide
  std::vector<int> floor_checked_;          // capsules checked against the floor z = 0
  std::vector<std::string> home_overlaps_;
  mutable std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> world_;  // scratch: segments in the world
};

// The arm's collision check for six joint angles, with the kinematics of the robot model: what the bridge asks
// before it sends a goal, a start or a set-point. The joints named by `moving` (arm joint indices) move during an
// episode; the others are held, so they are rigid with their parent link (the Simbody model welds them).
class ArmCollisions {
 public:
  // Throws robots::LoadError or std::runtime_error naming the file and what is missing.
  ArmCollisions(const std::string &urdf, const std::vector<int> &moving);
  // The same on a loaded robot model (its joints and links by name; throws std::runtime_error).
  ArmCollisions(robots::RobotModel model, const std::vector<int> &moving);
  // "" when q is free, else what touches ("foreArm_Link with floor").
  std::string at(const ArmJoints &q) const;
  const CapsuleModel &capsules() const { return capsules_; }

 private:
  robots::RobotModel model_;
  std::array<int, kArmJoints> movable_index_{};  // arm joint k -> its index in model_.movable_joints()
  CapsuleModel capsules_;
  mutable std::vector<double> q_;  // scratch: every movable joint
};

}  // namespace aacher::aubo
